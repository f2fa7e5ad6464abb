//! Triangle meshes from STL, OBJ and COLLADA files.
//!
//! # Supported
//! - **STL** (binary and ASCII) through `stl_io`.
//! - **OBJ** through `tobj` (faces triangulated; materials ignored, a missing `.mtl` is fine).
//! - **COLLADA** (`.dae`) through a small reader of our own on `roxmltree` (already a
//!   dependency): `dae-parser` 0.11, the one COLLADA crate found, would bring a second XML stack
//!   (minidom / quick-xml) and an older nalgebra, for a subset URDF meshes barely use. Read:
//!   `<triangles>`, `<polylist>` and `<polygons>` (fan-triangulated) of every `<geometry>`
//!   instanced by the `<visual_scene>` (node `<matrix>`, `<translate>`, `<rotate>`, `<scale>` and
//!   `<instance_node>` applied), or of every geometry when no scene instances any;
//!   `<asset><unit meter>` applied.
//!
//! # Limitations
//! - COLLADA `<up_axis>` is ignored, as ROS tools (MoveIt's geometric_shapes, which undoes
//!   assimp's up-axis rotation) do: URDF meshes are authored in the link frame.
//! - COLLADA `<tristrips>`, `<trifans>`, controllers (skinning) and morphs are not read; lines
//!   and points carry no surface and are skipped.

use std::path::Path;

use nalgebra::{Matrix4, Point3, Rotation3, Unit, Vector3};

/// A triangle mesh in its file's frame, scaled to metres \[m\].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions \[m\].
    pub vertices: Vec<Vector3<f64>>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Axis-aligned bounding box (min, max) of the vertices, `None` for an empty mesh.
    pub fn bounding_box(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
        )
    }

    /// The mesh with every vertex multiplied component-wise by `scale` (URDF `<mesh scale>`).
    /// A negative component mirrors the mesh; triangle winding is flipped to keep it outward.
    pub fn scaled(mut self, scale: &Vector3<f64>) -> Self {
        for v in &mut self.vertices {
            *v = v.component_mul(scale);
        }
        if scale.x * scale.y * scale.z < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
        self
    }
}

/// Read a mesh file, choosing the format by extension (case-insensitive: `stl`, `obj`, `dae`).
/// The error is a plain message; the caller adds the file and the link.
pub fn load_mesh(path: &Path) -> Result<TriangleMesh, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mesh = match ext.as_str() {
        "stl" => load_stl(path)?,
        "obj" => load_obj(path)?,
        "dae" => {
            let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
            parse_collada(&text)?
        }
        other => {
            return Err(format!(
                "unsupported mesh format \"{other}\" (expected .stl, .obj or .dae)"
            ))
        }
    };
    if mesh.triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    if mesh
        .vertices
        .iter()
        .any(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err("the mesh has non-finite vertex coordinates".into());
    }
    Ok(mesh)
}

fn load_stl(path: &Path) -> Result<TriangleMesh, String> {
    let mut file = std::io::BufReader::new(std::fs::File::open(path).map_err(|e| e.to_string())?);
    let m = stl_io::read_stl(&mut file).map_err(|e| format!("invalid STL: {e}"))?;
    let vertices = m
        .vertices
        .iter()
        .map(|v| Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64))
        .collect();
    let n = m.vertices.len();
    let mut triangles = Vec::with_capacity(m.faces.len());
    for f in &m.faces {
        let [a, b, c] = f.vertices;
        if a >= n || b >= n || c >= n {
            return Err("invalid STL: vertex index out of range".into());
        }
        triangles.push([a as u32, b as u32, c as u32]);
    }
    Ok(TriangleMesh {
        vertices,
        triangles,
    })
}

fn load_obj(path: &Path) -> Result<TriangleMesh, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) =
        tobj::load_obj(path, &opts).map_err(|e| format!("invalid OBJ: {e}"))?;
    let mut out = TriangleMesh::default();
    for m in models {
        let base = out.vertices.len() as u32;
        let p = &m.mesh.positions;
        for c in p.chunks_exact(3) {
            out.vertices
                .push(Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64));
        }
        let n = (p.len() / 3) as u32;
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err("invalid OBJ: vertex index out of range".into());
            }
            out.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(out)
}

/// Parse COLLADA text (see the module docs for what is read).
pub fn parse_collada(text: &str) -> Result<TriangleMesh, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("invalid XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Err(format!(
            "expected a <COLLADA> root element, found <{}>",
            root.tag_name().name()
        ));
    }
    let meter = child(root, "asset")
        .and_then(|a| child(a, "unit"))
        .and_then(|u| u.attribute("meter"))
        .map(|m| {
            m.trim()
                .parse::<f64>()
                .map_err(|_| format!("<unit meter=\"{m}\">: not a number"))
        })
        .transpose()?
        .unwrap_or(1.0);
    if !(meter > 0.0 && meter.is_finite()) {
        return Err(format!("<unit meter=\"{meter}\">: must be positive"));
    }
    let by_id = |id: &str| {
        doc.descendants()
            .find(|n| n.is_element() && n.attribute("id") == Some(id))
    };
    let mut out = TriangleMesh::default();
    // The scene: <scene><instance_visual_scene url="#id"/>, else the first visual scene.
    let scene = child(root, "scene")
        .and_then(|s| child(s, "instance_visual_scene"))
        .and_then(|i| i.attribute("url"))
        .and_then(|u| by_id(u.trim_start_matches('#')))
        .or_else(|| doc.descendants().find(|n| n.has_tag_name("visual_scene")));
    let mut instanced = false;
    if let Some(scene) = scene {
        for node in scene.children().filter(|n| n.has_tag_name("node")) {
            walk_node(
                node,
                &Matrix4::identity(),
                &by_id,
                &mut out,
                &mut instanced,
                0,
            )?;
        }
    }
    if !instanced {
        for g in doc.descendants().filter(|n| n.has_tag_name("geometry")) {
            read_geometry(g, &Matrix4::identity(), &mut out)?;
        }
    }
    for v in &mut out.vertices {
        *v *= meter;
    }
    Ok(out)
}

fn child<'a, 'i>(n: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(name))
}

fn floats(n: roxmltree::Node) -> Result<Vec<f64>, String> {
    n.text()
        .unwrap_or("")
        .split_whitespace()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("<{}>: \"{t}\" is not a number", n.tag_name().name()))
        })
        .collect()
}

fn ints(n: roxmltree::Node) -> Result<Vec<usize>, String> {
    n.text()
        .unwrap_or("")
        .split_whitespace()
        .map(|t| {
            t.parse::<usize>()
                .map_err(|_| format!("<{}>: \"{t}\" is not an index", n.tag_name().name()))
        })
        .collect()
}

fn walk_node<'a, 'i>(
    node: roxmltree::Node<'a, 'i>,
    parent: &Matrix4<f64>,
    by_id: &dyn Fn(&str) -> Option<roxmltree::Node<'a, 'i>>,
    out: &mut TriangleMesh,
    instanced: &mut bool,
    depth: usize,
) -> Result<(), String> {
    if depth > 64 {
        return Err("<node> nesting deeper than 64 (cyclic <instance_node>?)".into());
    }
    let mut m = *parent;
    for c in node.children().filter(|c| c.is_element()) {
        let v = || floats(c);
        let local = match c.tag_name().name() {
            "matrix" => {
                let f = v()?;
                if f.len() != 16 {
                    return Err("<matrix> needs 16 numbers".into());
                }
                Matrix4::from_row_slice(&f)
            }
            "translate" => {
                let f = v()?;
                if f.len() != 3 {
                    return Err("<translate> needs 3 numbers".into());
                }
                Matrix4::new_translation(&Vector3::new(f[0], f[1], f[2]))
            }
            "rotate" => {
                let f = v()?;
                if f.len() != 4 {
                    return Err("<rotate> needs 4 numbers (axis, angle in degrees)".into());
                }
                let axis = Vector3::new(f[0], f[1], f[2]);
                match Unit::try_new(axis, 1e-12) {
                    Some(a) => Rotation3::from_axis_angle(&a, f[3].to_radians()).to_homogeneous(),
                    None => Matrix4::identity(),
                }
            }
            "scale" => {
                let f = v()?;
                if f.len() != 3 {
                    return Err("<scale> needs 3 numbers".into());
                }
                Matrix4::new_nonuniform_scaling(&Vector3::new(f[0], f[1], f[2]))
            }
            _ => continue,
        };
        m *= local;
    }
    for c in node.children().filter(|c| c.is_element()) {
        match c.tag_name().name() {
            "instance_geometry" => {
                let url = c.attribute("url").unwrap_or("");
                let g = by_id(url.trim_start_matches('#')).ok_or_else(|| {
                    format!("<instance_geometry url=\"{url}\">: no such geometry")
                })?;
                read_geometry(g, &m, out)?;
                *instanced = true;
            }
            "instance_node" => {
                let url = c.attribute("url").unwrap_or("");
                let n = by_id(url.trim_start_matches('#'))
                    .ok_or_else(|| format!("<instance_node url=\"{url}\">: no such node"))?;
                walk_node(n, &m, by_id, out, instanced, depth + 1)?;
            }
            "node" => walk_node(c, &m, by_id, out, instanced, depth + 1)?,
            _ => {}
        }
    }
    Ok(())
}

/// Append the triangles of one `<geometry>` transformed by `m`.
fn read_geometry(
    g: roxmltree::Node,
    m: &Matrix4<f64>,
    out: &mut TriangleMesh,
) -> Result<(), String> {
    let Some(mesh) = child(g, "mesh") else {
        return Ok(());
    };
    let gid = g.attribute("id").unwrap_or("?");
    let source = |id: &str| -> Result<Vec<Vector3<f64>>, String> {
        let id = id.trim_start_matches('#');
        let s = mesh
            .children()
            .find(|c| c.has_tag_name("source") && c.attribute("id") == Some(id))
            .ok_or_else(|| format!("geometry \"{gid}\": no <source id=\"{id}\">"))?;
        let data = floats(
            child(s, "float_array").ok_or_else(|| format!("source \"{id}\": no <float_array>"))?,
        )?;
        let stride = child(s, "technique_common")
            .and_then(|t| child(t, "accessor"))
            .and_then(|a| a.attribute("stride"))
            .and_then(|v| v.parse::<usize>().ok())
            .unwrap_or(3);
        if stride < 3 {
            return Err(format!("source \"{id}\": stride {stride} < 3"));
        }
        Ok(data
            .chunks_exact(stride)
            .map(|c| Vector3::new(c[0], c[1], c[2]))
            .collect())
    };
    let vertices =
        child(mesh, "vertices").ok_or_else(|| format!("geometry \"{gid}\": no <vertices>"))?;
    let vid = vertices.attribute("id").unwrap_or("");
    let pos_src = vertices
        .children()
        .find(|c| c.has_tag_name("input") && c.attribute("semantic") == Some("POSITION"))
        .and_then(|c| c.attribute("source"))
        .ok_or_else(|| format!("geometry \"{gid}\": <vertices> has no POSITION input"))?;
    let positions = source(pos_src)?;
    let base = out.vertices.len();
    for p in &positions {
        out.vertices
            .push(m.transform_point(&Point3::from(*p)).coords);
    }
    let n = positions.len();
    for prim in mesh.children().filter(|c| c.is_element()) {
        let kind = prim.tag_name().name();
        if !matches!(kind, "triangles" | "polylist" | "polygons") {
            continue;
        }
        let inputs: Vec<_> = prim
            .children()
            .filter(|c| c.has_tag_name("input"))
            .collect();
        let stride = inputs
            .iter()
            .filter_map(|i| i.attribute("offset").and_then(|o| o.parse::<usize>().ok()))
            .max()
            .unwrap_or(0)
            + 1;
        let voff = inputs
            .iter()
            .find(|i| {
                i.attribute("semantic") == Some("VERTEX")
                    && i.attribute("source").map(|s| s.trim_start_matches('#')) == Some(vid)
            })
            .or_else(|| {
                inputs
                    .iter()
                    .find(|i| i.attribute("semantic") == Some("VERTEX"))
            })
            .and_then(|i| i.attribute("offset").and_then(|o| o.parse::<usize>().ok()))
            .ok_or_else(|| format!("geometry \"{gid}\": <{kind}> has no VERTEX input"))?;
        let mut polygon = |idx: &[usize]| -> Result<(), String> {
            let vs: Vec<usize> = idx.chunks_exact(stride).map(|c| c[voff]).collect();
            if let Some(bad) = vs.iter().find(|&&v| v >= n) {
                return Err(format!(
                    "geometry \"{gid}\": vertex index {bad} out of range (0..{n})"
                ));
            }
            for k in 1..vs.len().saturating_sub(1) {
                out.triangles.push([
                    (base + vs[0]) as u32,
                    (base + vs[k]) as u32,
                    (base + vs[k + 1]) as u32,
                ]);
            }
            Ok(())
        };
        match kind {
            "triangles" => {
                let p = child(prim, "p").map(ints).transpose()?.unwrap_or_default();
                for tri in p.chunks_exact(3 * stride) {
                    polygon(tri)?;
                }
            }
            "polylist" => {
                let p = child(prim, "p").map(ints).transpose()?.unwrap_or_default();
                let vcount = child(prim, "vcount")
                    .map(ints)
                    .transpose()?
                    .unwrap_or_default();
                let mut at = 0;
                for c in vcount {
                    let end = at + c * stride;
                    if end > p.len() {
                        return Err(format!(
                            "geometry \"{gid}\": <polylist> <vcount> exceeds <p>"
                        ));
                    }
                    polygon(&p[at..end])?;
                    at = end;
                }
            }
            _ => {
                for p in prim.children().filter(|c| c.has_tag_name("p")) {
                    polygon(&ints(p)?)?;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collada_triangles_polylist_units_and_node_transform() {
        // A unit right triangle as <triangles> and a unit square as <polylist>, in centimetres,
        // instanced through a node translated by (100, 0, 0) cm and scaled by 2.
        let dae = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit meter="0.01" name="centimeter"/><up_axis>Y_UP</up_axis></asset>
 <library_geometries>
  <geometry id="g"><mesh>
   <source id="g-pos"><float_array id="g-arr" count="12">0 0 0 1 0 0 0 1 0 1 1 0</float_array>
    <technique_common><accessor source="#g-arr" count="4" stride="3"/></technique_common></source>
   <source id="g-n"><float_array id="g-narr" count="3">0 0 1</float_array></source>
   <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
   <triangles count="1"><input semantic="VERTEX" source="#g-v" offset="0"/>
    <input semantic="NORMAL" source="#g-n" offset="1"/><p>0 0 1 0 2 0</p></triangles>
   <polylist count="1"><input semantic="VERTEX" source="#g-v" offset="0"/><vcount>4</vcount><p>0 1 3 2</p></polylist>
  </mesh></geometry>
 </library_geometries>
 <library_visual_scenes><visual_scene id="s">
  <node id="n"><translate>100 0 0</translate><scale>2 2 2</scale><instance_geometry url="#g"/></node>
 </visual_scene></library_visual_scenes>
 <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;
        let m = parse_collada(dae).unwrap();
        assert_eq!(m.triangles.len(), 3);
        let (lo, hi) = m.bounding_box().unwrap();
        assert!((lo - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-15, "{lo}");
        assert!((hi - Vector3::new(1.02, 0.02, 0.0)).norm() < 1e-15, "{hi}");
    }

    #[test]
    fn collada_errors_are_messages() {
        assert!(parse_collada("<COLLADA><library_geometries><geometry id='g'><mesh><vertices id='v'/></mesh></geometry></library_geometries></COLLADA>").unwrap_err().contains("POSITION"));
        assert!(parse_collada("<x/>").unwrap_err().contains("COLLADA"));
        assert!(parse_collada("<COLLADA>").unwrap_err().contains("XML"));
    }
}
