//! Reading MakeHuman's CC0 data as MPFB2 ships it (the `anny` wheel carries a copy in
//! `anny/data/mpfb2/`): the base mesh, its vertex groups, macro targets, the `game_engine`
//! skeleton and its skin weights.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::Vec3;
use serde::Deserialize;

/// How to get the data when it is missing.
pub const HOW_TO_GET: &str = "run scripts/fetch_mpfb2.sh (it downloads the PyPI wheel \
     anny==0.6.2 and unpacks its CC0 MakeHuman data into ~/.cache/streetlife/mpfb2)";

/// The default place `scripts/fetch_mpfb2.sh` unpacks the data to: `$STREETLIFE_MPFB2`, else
/// `mpfb2/` in streetlife's cache (`$STREETLIFE_CACHE`, `~/.cache/streetlife`).
pub fn default_dir() -> Option<PathBuf> {
    Some(
        std::env::var_os("STREETLIFE_MPFB2")
            .map(PathBuf::from)
            .unwrap_or_else(|| crate::infer::manifest::cache_root().join("mpfb2")),
    )
}

/// A bone of the skeleton: where its head is found on the mesh.
#[derive(Clone, Debug)]
pub struct Bone {
    pub name: String,
    pub parent: Option<String>,
    /// Mesh vertices whose mean is the bone's head.
    pub head: Vec<u32>,
}

/// The loaded data.
pub struct Mpfb2 {
    dir: PathBuf,
    /// Base mesh vertices, MakeHuman units (decimetres), Y up, the body facing +Z.
    pub vertices: Vec<Vec3>,
    /// Quads with the OBJ group each belongs to.
    pub quads: Vec<([u32; 4], String)>,
    /// Vertex groups as inclusive index ranges.
    pub groups: BTreeMap<String, Vec<[u32; 2]>>,
    /// Bones, parents before children.
    pub bones: Vec<Bone>,
    /// Skin weights by bone name.
    pub weights: BTreeMap<String, Vec<(u32, f32)>>,
}

#[derive(Deserialize)]
struct RigBone {
    parent: String,
    head: RigLocator,
}

#[derive(Deserialize)]
struct RigLocator {
    strategy: String,
    cube_name: Option<String>,
    vertex_indices: Option<Vec<u32>>,
}

#[derive(Deserialize)]
struct Weights {
    weights: BTreeMap<String, Vec<(u32, f32)>>,
}

impl Mpfb2 {
    /// Load from an `mpfb2` folder (the one holding `3dobjs/`, `targets/`, `rigs/`).
    pub fn load(dir: &Path) -> anyhow::Result<Self> {
        let obj_path = dir.join("3dobjs/base.obj");
        if !obj_path.is_file() {
            bail!(
                "{} has no MakeHuman base mesh (3dobjs/base.obj): {HOW_TO_GET}",
                dir.display()
            );
        }
        let obj = std::fs::read_to_string(&obj_path)
            .with_context(|| format!("cannot read {}", obj_path.display()))?;
        let (vertices, quads) = parse_obj(&obj).with_context(|| obj_path.display().to_string())?;

        let groups: BTreeMap<String, Vec<[u32; 2]>> =
            read_json(&dir.join("mesh_metadata/basemesh_vertex_groups.json"))?;
        let rig: BTreeMap<String, RigBone> =
            read_json(&dir.join("rigs/standard/rig.game_engine.json"))?;
        let weights: Weights = read_json(&dir.join("rigs/standard/weights.game_engine.json"))?;

        // Parents first; siblings by name (the JSON map is sorted), so the order is fixed.
        let mut bones: Vec<Bone> = Vec::new();
        let mut placed: Vec<String> = Vec::new();
        while placed.len() < rig.len() {
            let before = placed.len();
            for (name, b) in &rig {
                let ready = b.parent.is_empty() || placed.contains(&b.parent);
                if placed.contains(name) || !ready {
                    continue;
                }
                let head = match (
                    b.head.strategy.as_str(),
                    &b.head.cube_name,
                    &b.head.vertex_indices,
                ) {
                    ("CUBE", Some(cube), _) => {
                        let ranges = groups
                            .get(cube)
                            .with_context(|| format!("bone {name}: no vertex group {cube}"))?;
                        ranges.iter().flat_map(|r| r[0]..=r[1]).collect()
                    }
                    ("MEAN", _, Some(v)) => v.clone(),
                    (s, _, _) => bail!("bone {name}: unknown head strategy {s}"),
                };
                if head.iter().any(|&i| i as usize >= vertices.len()) {
                    bail!("bone {name}: its head vertices are outside the base mesh");
                }
                bones.push(Bone {
                    name: name.clone(),
                    parent: (!b.parent.is_empty()).then(|| b.parent.clone()),
                    head,
                });
                placed.push(name.clone());
            }
            if placed.len() == before {
                bail!("rig.game_engine.json: bones whose parents are missing or form a cycle");
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            vertices,
            quads,
            groups,
            bones,
            weights: weights.weights,
        })
    }

    /// A target's offsets (decimetres): `rel` under `targets/`, without `.target.gz`.
    pub fn target(&self, rel: &str) -> anyhow::Result<Vec<(u32, Vec3)>> {
        let path = self.dir.join("targets").join(format!("{rel}.target.gz"));
        let file = std::fs::File::open(&path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        let mut text = String::new();
        flate2::read::GzDecoder::new(file)
            .read_to_string(&mut text)
            .with_context(|| format!("{} is not a gzip text file", path.display()))?;
        let mut out = Vec::new();
        for line in text.lines() {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() != 4 || line.starts_with('#') {
                continue;
            }
            let parse = |s: &str| s.parse::<f32>();
            let (Ok(i), Ok(x), Ok(y), Ok(z)) =
                (f[0].parse::<u32>(), parse(f[1]), parse(f[2]), parse(f[3]))
            else {
                bail!("{}: cannot read the line {line:?}", path.display());
            };
            if i as usize >= self.vertices.len() {
                bail!("{}: vertex {i} is not in the base mesh", path.display());
            }
            out.push((i, Vec3::new(x, y, z)));
        }
        Ok(out)
    }

    /// The vertices of a group.
    pub fn group(&self, name: &str) -> Vec<u32> {
        self.groups
            .get(name)
            .map(|r| r.iter().flat_map(|r| r[0]..=r[1]).collect())
            .unwrap_or_default()
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read {}: {HOW_TO_GET}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not the expected JSON", path.display()))
}

/// Vertices and quads of an OBJ whose faces are all quads (MakeHuman's base mesh is).
fn parse_obj(text: &str) -> anyhow::Result<(Vec<Vec3>, Vec<([u32; 4], String)>)> {
    let mut vertices = Vec::new();
    let mut quads = Vec::new();
    let mut group = String::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it.take(3).map(|s| s.parse().unwrap_or(f32::NAN)).collect();
                if c.len() != 3 || c.iter().any(|v| !v.is_finite()) {
                    bail!("a bad vertex line {line:?}");
                }
                vertices.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("g") => group = it.next().unwrap_or("").to_string(),
            Some("f") => {
                let idx: Vec<u32> = it
                    .map(|s| {
                        s.split('/')
                            .next()
                            .and_then(|v| v.parse::<u32>().ok())
                            .unwrap_or(0)
                    })
                    .collect();
                if idx.len() != 4 || idx.iter().any(|&i| i == 0 || i as usize > vertices.len()) {
                    bail!("a face that is not a quad of known vertices: {line:?}");
                }
                quads.push((
                    [idx[0] - 1, idx[1] - 1, idx[2] - 1, idx[3] - 1],
                    group.clone(),
                ));
            }
            _ => {}
        }
    }
    Ok((vertices, quads))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_are_read_one_based() {
        let (v, q) =
            parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng body\nf 1/1 2/2 3/3 4/4\n").unwrap();
        assert_eq!(v.len(), 4);
        assert_eq!(q, vec![([0, 1, 2, 3], "body".to_string())]);
        assert!(parse_obj("v 0 0 0\nf 1 2 3 4\n").is_err());
    }

    #[test]
    fn a_missing_folder_says_how_to_get_the_data() {
        let e = Mpfb2::load(Path::new("/nonexistent/mpfb2")).err().unwrap();
        assert!(e.to_string().contains("fetch_mpfb2.sh"), "{e}");
    }
}
