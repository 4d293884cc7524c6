//! Checks a glTF must pass before Bevy is given it: the `gltf` crate validates the JSON's
//! indices, but not what they point at, and Bevy's loader trusts the data (a node cycle
//! recurses without end, an index past the vertices or a NaN reaches the renderer).
//!
//! - the node hierarchy is a forest: no cycle, no node with two parents;
//! - every buffer has its data (a missing or short buffer is named) and every view and
//!   accessor lies inside what it reads;
//! - every float accessor holds finite numbers;
//! - every primitive's indices point at its vertices, its joint indices at its skin's joints,
//!   and its attributes agree on the vertex count;
//! - every animation's key times are finite, non-negative and increasing.

use anyhow::bail;

/// Decode a `data:` URI's base64 payload (the glTF spec's embedded buffers and images).
pub fn decode_data_uri(uri: &str) -> anyhow::Result<Vec<u8>> {
    use base64::Engine;
    let Some((head, payload)) = uri.strip_prefix("data:").and_then(|r| r.split_once(',')) else {
        bail!("a data: URI without a comma before its payload");
    };
    if !head.ends_with(";base64") {
        bail!("a data: URI that is not base64 ({head})");
    }
    base64::engine::general_purpose::STANDARD
        .decode(payload.trim())
        .map_err(|e| anyhow::anyhow!("a data: URI whose base64 is broken ({e})"))
}

/// Check a parsed glTF against its buffers' bytes (one per `gltf.buffers()`, in order).
pub fn check(gltf: &gltf::Gltf, buffers: &[Vec<u8>]) -> anyhow::Result<()> {
    check_hierarchy(gltf)?;
    for buffer in gltf.buffers() {
        let have = buffers.get(buffer.index()).map_or(0, Vec::len);
        if have < buffer.length() {
            bail!(
                "buffer {} has {have} bytes, its byteLength says {}",
                buffer.index(),
                buffer.length()
            );
        }
    }
    for view in gltf.views() {
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|e| e > view.buffer().length()) {
            bail!(
                "buffer view {} reads bytes {}..{} of buffer {}, which has {}",
                view.index(),
                view.offset(),
                view.offset().saturating_add(view.length()),
                view.buffer().index(),
                view.buffer().length()
            );
        }
    }
    for accessor in gltf.accessors() {
        check_accessor(&accessor, buffers)?;
    }
    for mesh in gltf.meshes() {
        for prim in mesh.primitives() {
            check_primitive(gltf, &mesh, &prim, buffers)?;
        }
    }
    for anim in gltf.animations() {
        for channel in anim.channels() {
            let input = channel.sampler().input();
            let times = floats(&input, buffers)?;
            if times.iter().any(|t| !t.is_finite() || *t < 0.0)
                || times.windows(2).any(|w| w[1] <= w[0])
            {
                bail!(
                    "animation {} ({:?}): its key times (accessor {}) are not finite, non-negative and increasing",
                    anim.index(),
                    anim.name().unwrap_or(""),
                    input.index()
                );
            }
        }
    }
    Ok(())
}

/// The node hierarchy is a forest: each node has at most one parent, and no node is its own
/// ancestor.
fn check_hierarchy(gltf: &gltf::Gltf) -> anyhow::Result<()> {
    let n = gltf.nodes().len();
    let mut parent = vec![None; n];
    for node in gltf.nodes() {
        for child in node.children() {
            if let Some(p) = parent[child.index()] {
                bail!(
                    "node {} is a child of both node {p} and node {}: the node hierarchy must be a tree",
                    child.index(),
                    node.index()
                );
            }
            parent[child.index()] = Some(node.index());
        }
    }
    // With one parent each, a cycle is a walk up the parents that comes back.
    for start in 0..n {
        let mut at = start;
        for _ in 0..=n {
            match parent[at] {
                None => break,
                Some(p) if p == start => {
                    bail!("node {start} is its own ancestor: the node hierarchy has a cycle")
                }
                Some(p) => at = p,
            }
        }
    }
    Ok(())
}

fn component_size(c: gltf::accessor::DataType) -> usize {
    use gltf::accessor::DataType::*;
    match c {
        I8 | U8 => 1,
        I16 | U16 => 2,
        U32 | F32 => 4,
    }
}

/// The bytes of each element of a (non-sparse) accessor, checked to lie inside its view.
fn elements<'b>(
    accessor: &gltf::Accessor,
    buffers: &'b [Vec<u8>],
) -> anyhow::Result<Option<Vec<&'b [u8]>>> {
    let Some(view) = accessor.view() else {
        return Ok(None);
    };
    let size = component_size(accessor.data_type()) * accessor.dimensions().multiplicity();
    let stride = view.stride().unwrap_or(size);
    let count = accessor.count();
    if count == 0 {
        bail!("accessor {} has no elements", accessor.index());
    }
    let end = (count - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(accessor.offset() + size));
    if stride < size || end.is_none_or(|e| e > view.length()) {
        bail!(
            "accessor {} ({count} elements of {size} bytes, stride {stride}) reads past the end of buffer view {} ({} bytes)",
            accessor.index(),
            view.index(),
            view.length()
        );
    }
    let data = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
    Ok(Some(
        (0..count)
            .map(|i| {
                let at = accessor.offset() + i * stride;
                &data[at..at + size]
            })
            .collect(),
    ))
}

fn check_accessor(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> anyhow::Result<()> {
    let Some(items) = elements(accessor, buffers)? else {
        return Ok(());
    };
    if accessor.data_type() == gltf::accessor::DataType::F32 && !accessor.normalized() {
        let bad = items
            .iter()
            .flat_map(|e| e.chunks_exact(4))
            .any(|c| !f32::from_le_bytes([c[0], c[1], c[2], c[3]]).is_finite());
        if bad {
            bail!(
                "accessor {} holds an infinite or NaN number",
                accessor.index()
            );
        }
    }
    Ok(())
}

/// An accessor's values as f32, one per component.
fn floats(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> anyhow::Result<Vec<f32>> {
    let Some(items) = elements(accessor, buffers)? else {
        return Ok(Vec::new());
    };
    if accessor.data_type() != gltf::accessor::DataType::F32 {
        bail!("accessor {} should hold floats", accessor.index());
    }
    Ok(items
        .iter()
        .flat_map(|e| e.chunks_exact(4))
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Unsigned integers of an index or joint accessor, one per component.
fn uints(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> anyhow::Result<Vec<u32>> {
    use gltf::accessor::DataType::*;
    let Some(items) = elements(accessor, buffers)? else {
        return Ok(Vec::new());
    };
    let size = component_size(accessor.data_type());
    let read = |c: &[u8]| match accessor.data_type() {
        U8 => Ok(c[0] as u32),
        U16 => Ok(u16::from_le_bytes([c[0], c[1]]) as u32),
        U32 => Ok(u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        other => Err(anyhow::anyhow!(
            "accessor {} holds {other:?}, not unsigned integers",
            accessor.index()
        )),
    };
    items
        .iter()
        .flat_map(|e| e.chunks_exact(size))
        .map(read)
        .collect()
}

fn check_primitive(
    gltf: &gltf::Gltf,
    mesh: &gltf::Mesh,
    prim: &gltf::Primitive,
    buffers: &[Vec<u8>],
) -> anyhow::Result<()> {
    let what = || format!("mesh {} ({:?})", mesh.index(), mesh.name().unwrap_or(""));
    let Some(positions) = prim.get(&gltf::Semantic::Positions) else {
        bail!("{}: a primitive has no POSITION attribute", what());
    };
    let vertices = positions.count();
    for (semantic, accessor) in prim.attributes() {
        if accessor.count() != vertices {
            bail!(
                "{}: its {semantic:?} has {} elements for {vertices} vertices",
                what(),
                accessor.count()
            );
        }
    }
    if let Some(indices) = prim.indices()
        && let Some(&bad) = uints(&indices, buffers)?
            .iter()
            .find(|&&i| i as usize >= vertices)
    {
        bail!(
            "{}: index {bad} (accessor {}) points past its {vertices} vertices",
            what(),
            indices.index()
        );
    }
    // The largest joint any vertex uses must be a joint of every skin that draws this mesh.
    if let Some(joints) = prim.get(&gltf::Semantic::Joints(0)) {
        let max = uints(&joints, buffers)?.into_iter().max().unwrap_or(0) as usize;
        for node in gltf.nodes() {
            if node.mesh().map(|m| m.index()) == Some(mesh.index())
                && let Some(skin) = node.skin()
                && max >= skin.joints().count()
            {
                bail!(
                    "{}: a vertex uses joint {max}, but skin {} has {} joints",
                    what(),
                    skin.index(),
                    skin.joints().count()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use serde_json::{Value, json};

    use crate::agents::{AgentAsset, AgentKind, car_model, pedestrian_model};

    fn split(glb: &[u8]) -> (Value, Vec<u8>) {
        crate::agents::glb::split(glb).expect("a two-chunk GLB")
    }

    fn pack(json: &Value, bin: &[u8]) -> Vec<u8> {
        crate::agents::glb::pack(json, bin)
    }

    /// The built-in pedestrian as a .gltf with its buffer embedded as a data: URI.
    fn embedded_pedestrian() -> Vec<u8> {
        use base64::Engine;
        let (mut json, bin) = split(&pedestrian_model::generate());
        json["buffers"][0]["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        ));
        serde_json::to_vec(&json).unwrap()
    }

    fn refused(name: &str, bytes: Vec<u8>, kind: AgentKind) -> String {
        match AgentAsset::from_bytes(name, bytes, None, kind, None) {
            Ok(_) => panic!("{name} was accepted"),
            Err(e) => format!("{e:#}"),
        }
    }

    /// Byte offset in the BIN chunk of element `i` of accessor `a`.
    fn element_at(json: &Value, a: usize, i: usize, size: usize) -> usize {
        let acc = &json["accessors"][a];
        let view = &json["bufferViews"][acc["bufferView"].as_u64().unwrap() as usize];
        let stride = view["byteStride"].as_u64().map_or(size, |s| s as usize);
        view["byteOffset"].as_u64().unwrap_or(0) as usize
            + acc["byteOffset"].as_u64().unwrap_or(0) as usize
            + i * stride
    }

    #[test]
    fn an_embedded_gltf_is_read_like_its_glb() {
        let a = AgentAsset::from_bytes(
            "embedded.gltf",
            embedded_pedestrian(),
            None,
            AgentKind::Pedestrian,
            None,
        )
        .unwrap();
        let b = crate::agents::builtin_pedestrian();
        assert_eq!(a.clip.as_ref().map(|c| &c.1), Some(&"Walk".to_string()));
        assert!((a.height() - b.height()).abs() < 1e-5);
        let e = refused(
            "bad.gltf",
            br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,@@@"}]}"#.to_vec(),
            AgentKind::Car,
        );
        assert!(e.contains("base64"), "{e}");
    }

    #[test]
    fn a_node_cycle_is_refused_not_a_stack_overflow() {
        let (mut json, bin) = split(&car_model::generate());
        // The root's first child points back at the root.
        let root = json["scenes"][0]["nodes"][0].as_u64().unwrap() as usize;
        let child = json["nodes"][root]["children"][0].as_u64().unwrap() as usize;
        json["nodes"][child]["children"] = json!([root]);
        let e = refused("cycle.glb", pack(&json, &bin), AgentKind::Car);
        assert!(e.contains("cycle") || e.contains("both"), "{e}");
        // A self-loop on a leaf.
        let (mut json, bin) = split(&car_model::generate());
        let n = json["nodes"].as_array().unwrap().len() - 1;
        json["nodes"][n]["children"] = json!([n]);
        let e = refused("loop.glb", pack(&json, &bin), AgentKind::Car);
        assert!(
            e.contains("cycle.glb") || e.contains("loop.glb"),
            "names the file: {e}"
        );
        assert!(e.contains("cycle") || e.contains("both"), "{e}");
    }

    #[test]
    fn indices_past_the_vertices_are_refused() {
        let (json, mut bin) = split(&pedestrian_model::generate());
        let prim = &json["meshes"][0]["primitives"][0];
        let indices = prim["indices"].as_u64().unwrap() as usize;
        let at = element_at(&json, indices, 5, 4);
        let big: u32 = 1_000_000;
        let width = match json["accessors"][indices]["componentType"]
            .as_u64()
            .unwrap()
        {
            5125 => 4,
            5123 => 2,
            _ => 1,
        };
        bin[at..at + width].copy_from_slice(&big.to_le_bytes()[..width]);
        let e = refused("indices.glb", pack(&json, &bin), AgentKind::Pedestrian);
        assert!(e.contains("points past"), "{e}");
    }

    #[test]
    fn infinite_positions_and_key_times_are_refused() {
        let (json, mut bin) = split(&pedestrian_model::generate());
        let pos = json["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize;
        let at = element_at(&json, pos, 3, 12);
        bin[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let e = refused("inf.glb", pack(&json, &bin), AgentKind::Pedestrian);
        assert!(e.contains("infinite or NaN"), "{e}");

        let (json, mut bin) = split(&pedestrian_model::generate());
        let input = json["animations"][0]["samplers"][0]["input"]
            .as_u64()
            .unwrap() as usize;
        let at = element_at(&json, input, 1, 4);
        bin[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = refused("times.glb", pack(&json, &bin), AgentKind::Pedestrian);
        assert!(e.contains("NaN") || e.contains("key times"), "{e}");
    }

    #[test]
    fn missing_and_short_buffers_are_refused() {
        let (mut json, bin) = split(&car_model::generate());
        // Its BIN chunk cut to half: the views read past it.
        let e = refused(
            "short.glb",
            pack(&json, &bin[..bin.len() / 2]),
            AgentKind::Car,
        );
        assert!(e.contains("bytes"), "{e}");
        // An external buffer that is not there.
        json["buffers"][0]["uri"] = json!("car_missing.bin");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("car.gltf");
        std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        let e = AgentAsset::from_file(&path, AgentKind::Car, None).unwrap_err();
        let e = format!("{e:#}");
        assert!(e.contains("car_missing.bin"), "{e}");
        // Views that reach past their buffer.
        let (mut json, bin) = split(&car_model::generate());
        json["bufferViews"][0]["byteLength"] = json!(bin.len() * 4);
        let e = refused("view.glb", pack(&json, &bin), AgentKind::Car);
        assert!(e.contains("buffer view"), "{e}");
    }

    #[test]
    fn every_model_in_the_testdata_is_accepted() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata");
        let mut seen = 0;
        for (dir, kind) in [
            ("humans", AgentKind::Pedestrian),
            ("vehicles", AgentKind::Car),
        ] {
            let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                if !matches!(p.extension().and_then(|x| x.to_str()), Some("glb" | "gltf")) {
                    continue;
                }
                let a = AgentAsset::from_file(&p, kind, None)
                    .unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
                assert!(a.height() > 0.0, "{}", p.display());
                seen += 1;
            }
        }
        assert!(seen >= 8, "{seen} models in {}", root.display());
    }
}
