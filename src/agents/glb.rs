//! A small writer for binary glTF (GLB) files: the built-in agents are generated with it.

use serde_json::{Value, json};

/// Collects binary data, accessors and JSON objects; [`GlbBuilder::finish`] packs a GLB.
#[derive(Default)]
pub struct GlbBuilder {
    bin: Vec<u8>,
    pub buffer_views: Vec<Value>,
    pub accessors: Vec<Value>,
    pub meshes: Vec<Value>,
    pub materials: Vec<Value>,
    pub nodes: Vec<Value>,
    pub skins: Vec<Value>,
    pub animations: Vec<Value>,
    /// glTF extensions the document uses (`extensionsUsed`).
    pub extensions_used: Vec<&'static str>,
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

impl GlbBuilder {
    fn push_view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.buffer_views.push(view);
        self.buffer_views.len() - 1
    }

    /// A float accessor of `kind` ("SCALAR", "VEC3", "VEC4", "MAT4", ...) with `n` components each.
    pub fn floats(
        &mut self,
        data: &[f32],
        kind: &str,
        n: usize,
        vertex: bool,
        with_bounds: bool,
    ) -> usize {
        let view = self.push_view(bytemuck::cast_slice(data), vertex.then_some(ARRAY_BUFFER));
        let mut acc = json!({ "bufferView": view, "componentType": FLOAT, "count": data.len() / n, "type": kind });
        if with_bounds {
            let mut min = vec![f32::INFINITY; n];
            let mut max = vec![f32::NEG_INFINITY; n];
            for c in data.chunks(n) {
                for i in 0..n {
                    min[i] = min[i].min(c[i]);
                    max[i] = max[i].max(c[i]);
                }
            }
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    pub fn joints(&mut self, data: &[u16]) -> usize {
        let view = self.push_view(bytemuck::cast_slice(data), Some(ARRAY_BUFFER));
        self.accessors.push(json!({ "bufferView": view, "componentType": UNSIGNED_SHORT, "count": data.len() / 4, "type": "VEC4" }));
        self.accessors.len() - 1
    }

    pub fn indices(&mut self, data: &[u32]) -> usize {
        let view = self.push_view(bytemuck::cast_slice(data), Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(json!({ "bufferView": view, "componentType": UNSIGNED_INT, "count": data.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }

    pub fn material(&mut self, name: &str, rgb: [f32; 3], roughness: f32, metallic: f32) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
                "metallicFactor": metallic,
                "roughnessFactor": roughness
            }
        }));
        self.materials.len() - 1
    }

    /// Give `material` a clear coat (KHR_materials_clearcoat): a glossy layer over its base, as
    /// car paint has.
    pub fn clearcoat(&mut self, material: usize, factor: f32, roughness: f32) {
        self.materials[material]["extensions"] = json!({
            "KHR_materials_clearcoat": {
                "clearcoatFactor": factor,
                "clearcoatRoughnessFactor": roughness
            }
        });
        if !self.extensions_used.contains(&"KHR_materials_clearcoat") {
            self.extensions_used.push("KHR_materials_clearcoat");
        }
    }

    pub fn node(&mut self, node: Value) -> usize {
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    /// Pack everything into GLB bytes, with `scene_roots` as the nodes of scene 0.
    pub fn finish(self, scene_roots: &[usize], generator: &str) -> Vec<u8> {
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": generator },
            "scene": 0,
            "scenes": [ { "nodes": scene_roots } ],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.buffer_views,
            "buffers": [ { "byteLength": self.bin.len() } ]
        });
        if !self.skins.is_empty() {
            doc["skins"] = json!(self.skins);
        }
        if !self.animations.is_empty() {
            doc["animations"] = json!(self.animations);
        }
        if !self.extensions_used.is_empty() {
            doc["extensionsUsed"] = json!(self.extensions_used);
        }
        pack(&doc, &self.bin)
    }
}

/// A GLB file of a glTF JSON document and its binary chunk (each padded to 4 bytes).
pub fn pack(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json_bytes = serde_json::to_vec(doc).expect("glTF JSON serialises");
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// A GLB's JSON document and binary chunk (`None` if it is not a two-chunk GLB).
pub fn split(glb: &[u8]) -> Option<(Value, Vec<u8>)> {
    let word = |at: usize| {
        glb.get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let json_len = word(12)?;
    let json = serde_json::from_slice(glb.get(20..20 + json_len)?).ok()?;
    let bin_at = 20 + json_len;
    let bin_len = word(bin_at)?;
    Some((json, glb.get(bin_at + 8..bin_at + 8 + bin_len)?.to_vec()))
}

/// Flat-shaded geometry under construction: positions, normals, indices (and joints).
#[derive(Default, Clone)]
pub struct MeshData {
    pub positions: Vec<f32>,
    pub normals: Vec<f32>,
    pub joints: Vec<u16>,
    pub indices: Vec<u32>,
}

impl MeshData {
    /// An axis-aligned box from `min` to `max`, all of it bound to `joint`.
    pub fn add_box(&mut self, min: [f32; 3], max: [f32; 3], joint: u16) {
        let faces: [([f32; 3], [[f32; 3]; 4]); 6] = [
            (
                [1.0, 0.0, 0.0],
                [
                    [max[0], min[1], max[2]],
                    [max[0], min[1], min[2]],
                    [max[0], max[1], min[2]],
                    [max[0], max[1], max[2]],
                ],
            ),
            (
                [-1.0, 0.0, 0.0],
                [
                    [min[0], min[1], min[2]],
                    [min[0], min[1], max[2]],
                    [min[0], max[1], max[2]],
                    [min[0], max[1], min[2]],
                ],
            ),
            (
                [0.0, 1.0, 0.0],
                [
                    [min[0], max[1], max[2]],
                    [max[0], max[1], max[2]],
                    [max[0], max[1], min[2]],
                    [min[0], max[1], min[2]],
                ],
            ),
            (
                [0.0, -1.0, 0.0],
                [
                    [min[0], min[1], min[2]],
                    [max[0], min[1], min[2]],
                    [max[0], min[1], max[2]],
                    [min[0], min[1], max[2]],
                ],
            ),
            (
                [0.0, 0.0, 1.0],
                [
                    [min[0], min[1], max[2]],
                    [max[0], min[1], max[2]],
                    [max[0], max[1], max[2]],
                    [min[0], max[1], max[2]],
                ],
            ),
            (
                [0.0, 0.0, -1.0],
                [
                    [max[0], min[1], min[2]],
                    [min[0], min[1], min[2]],
                    [min[0], max[1], min[2]],
                    [max[0], max[1], min[2]],
                ],
            ),
        ];
        for (n, quad) in faces {
            self.add_quad(quad, n, joint);
        }
    }

    /// A quad (counter-clockwise seen from where `n` points), flat normal `n`.
    pub fn add_quad(&mut self, quad: [[f32; 3]; 4], n: [f32; 3], joint: u16) {
        let base = (self.positions.len() / 3) as u32;
        for p in quad {
            self.positions.extend_from_slice(&p);
            self.normals.extend_from_slice(&n);
            self.joints.extend_from_slice(&[joint, 0, 0, 0]);
        }
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// A quad with a normal at each corner (a smooth surface across its edges).
    pub fn add_quad_smooth(&mut self, quad: [[f32; 3]; 4], normals: [[f32; 3]; 4], joint: u16) {
        let base = (self.positions.len() / 3) as u32;
        for (p, n) in quad.iter().zip(normals) {
            self.positions.extend_from_slice(p);
            self.normals.extend_from_slice(&n);
            self.joints.extend_from_slice(&[joint, 0, 0, 0]);
        }
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Write this as one primitive with `material`; skinned if `skinned`.
    pub fn primitive(&self, b: &mut GlbBuilder, material: usize, skinned: bool) -> Value {
        let pos = b.floats(&self.positions, "VEC3", 3, true, true);
        let nrm = b.floats(&self.normals, "VEC3", 3, true, false);
        let idx = b.indices(&self.indices);
        let mut attributes = json!({ "POSITION": pos, "NORMAL": nrm });
        if skinned {
            let j = b.joints(&self.joints);
            let weights: Vec<f32> = (0..self.positions.len() / 3)
                .flat_map(|_| [1.0, 0.0, 0.0, 0.0])
                .collect();
            let w = b.floats(&weights, "VEC4", 4, true, false);
            attributes["JOINTS_0"] = json!(j);
            attributes["WEIGHTS_0"] = json!(w);
        }
        json!({ "attributes": attributes, "indices": idx, "material": material })
    }
}

/// A rotation about the X axis as a glTF quaternion [x, y, z, w].
pub fn quat_x(angle: f32) -> [f32; 4] {
    let (s, c) = (0.5 * angle).sin_cos();
    [s, 0.0, 0.0, c]
}
