//! The mesh module's tests, on meshes made in code (`make`) and on files
//! other tools wrote (tests/data/meshes/).

pub use super::make::{box_mesh, uv_sphere};
use super::*;

pub fn mesh(v: Vec<Vec3>, t: Vec<[u32; 3]>) -> Result<Mesh, MeshError> {
    super::make::single(v, t)
}

#[test]
fn a_box_mesh_measures_and_contains_as_the_box_does() {
    let (v, t) = box_mesh([0.0; 3], [2.0, 1.0, 3.0]);
    let m = mesh(v, t).unwrap();
    assert!((m.volume() - 6.0).abs() < 1e-12);
    assert!((m.area() - 22.0).abs() < 1e-12);
    assert!(m.notes().is_empty());
    assert!(m.contains(&[1.0, 0.5, 1.5]));
    assert!(!m.contains(&[2.5, 0.5, 1.5]));
    assert!((m.signed_distance(&[1.0, 0.5, 1.5]) + 0.5).abs() < 1e-12);
    assert!((m.signed_distance(&[3.0, 0.5, 1.5]) - 1.0).abs() < 1e-12);
    // a row through the box's edges and along its faces: every site of the
    // closed box [0, 2] counts once
    let mut inside = vec![false; 5];
    m.row(0.5, 1.5, -0.5, 0.5, &mut inside);
    assert_eq!(inside, [false, true, true, true, true]);
    m.row(0.0, 0.0, 0.25, 0.5, &mut inside[..4]);
    assert_eq!(&inside[..4], [true, true, true, true]);
}

#[test]
fn an_inside_out_mesh_is_flipped_with_a_note_and_a_nested_one_is_a_hole() {
    let (v, mut t) = box_mesh([0.0; 3], [4.0; 3]);
    for tri in &mut t {
        tri.swap(1, 2);
    }
    let m = mesh(v.clone(), t.clone()).unwrap();
    assert!((m.volume() - 64.0).abs() < 1e-9);
    assert_eq!(m.notes().len(), 1, "{:?}", m.notes());
    // a box inside, oriented outward as a body would be: a hole
    let (vi, ti) = box_mesh([1.0; 3], [2.0; 3]);
    let (v, t) = box_mesh([0.0; 3], [4.0; 3]);
    let base = v.len() as u32;
    let mut all_v = v;
    all_v.extend(vi);
    let mut all_t = t;
    all_t.extend(ti.iter().map(|tri| tri.map(|k| k + base)));
    let m = mesh(all_v, all_t).unwrap();
    assert!((m.volume() - 63.0).abs() < 1e-9, "{}", m.volume());
    assert_eq!(m.components().len(), 2);
    assert!(m.components()[1].hole);
    assert!(!m.contains(&[1.5; 3]));
    assert!(m.contains(&[0.5; 3]));
}

#[test]
fn a_sphere_mesh_is_close_to_the_sphere() {
    let (v, t) = uv_sphere(2.0, 40, 80);
    let m = mesh(v, t).unwrap();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    assert!((m.volume() / exact - 1.0).abs() < 0.01, "{}", m.volume());
    assert!(m.contains(&[0.0, 0.0, 0.0]));
    assert!(m.contains(&[1.9, 0.0, 0.0]));
    assert!(!m.contains(&[2.01, 0.0, 0.0]));
    assert!((m.signed_distance(&[0.0; 3]) + 2.0).abs() < 0.01);
    let s = m.summary();
    assert_eq!(
        (s.triangles, s.groups.clone(), s.components),
        (2 * 40 * 80 - 2 * 80, vec!["stl".to_string()], 1)
    );
    assert_eq!(m.groups()[0].triangles.len(), s.triangles);
    assert!(m.group_distance("stl", &[3.0, 0.0, 0.0]).unwrap() > 0.99);
    let e = m.group_distance("lid", &[0.0; 3]).unwrap_err();
    assert_eq!(e.problem, Problem::UnknownGroup);
}

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/meshes")
        .join(name)
}

fn read(name: &str) -> Mesh {
    read_path(&fixture(name), None, DEFAULT_MAX_TRIANGLES).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Volume of trimesh's icosphere of radius 2 (80 or 320 triangles).
fn icosphere_volume(m: &Mesh) {
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    assert!(
        m.volume() < exact && m.volume() > 0.85 * exact,
        "{}",
        m.volume()
    );
}

#[test]
fn each_reader_reads_files_other_tools_wrote() {
    // trimesh 4: binary and ASCII STL, ASCII and binary PLY of one icosphere
    for name in ["sphere_binary.stl", "sphere_binary.ply", "sphere_ascii.ply"] {
        let m = read(name);
        assert_eq!(m.summary().triangles, 320, "{name}");
        icosphere_volume(&m);
        assert!(m.notes().is_empty(), "{name}: {:?}", m.notes());
    }
    let m = read("sphere_ascii.stl");
    assert_eq!((m.format(), m.summary().triangles), (Format::Stl, 80));
    assert_eq!(read("sphere_binary.ply").format(), Format::Ply);
    icosphere_volume(&m);
    // numpy-stl: a binary STL whose header starts with "solid"
    let m = read("tetra_solid_header.stl");
    assert_eq!(m.summary().triangles, 4);
    assert!((m.volume() - 1.0 / 6.0).abs() < 1e-7);
    // trimesh's OBJ and GLB of a box with a spherical cavity, two named groups
    for name in ["box_with_cavity.obj", "box_with_cavity.glb"] {
        let m = read(name);
        let s = m.summary();
        let mut groups = s.groups.clone();
        groups.sort();
        assert_eq!(groups, ["body", "cavity"], "{name}");
        assert_eq!(s.components, 2, "{name}");
        assert_eq!(
            m.components().iter().filter(|c| c.hole).count(),
            1,
            "{name}"
        );
        let cavity = m.components().iter().find(|c| c.hole).unwrap().volume;
        assert!(
            (m.volume() - (6.0 - cavity)).abs() < 1e-5,
            "{name}: {}",
            m.volume()
        );
        assert!(!m.contains(&[1.0, 0.5, 1.5]), "{name}");
        assert!(m.contains(&[0.2, 0.5, 1.5]), "{name}");
        let body = m.groups().into_iter().find(|g| g.name == "body").unwrap();
        assert_eq!(body.triangles.len(), 12, "{name}");
        // the cavity's faces are 0.3 from its centre; the body's 0.5
        let d = m.group_distance("cavity", &[1.0, 0.5, 1.5]).unwrap();
        assert!((0.27..=0.3).contains(&d), "{name}: {d}");
        assert!((m.group_distance("body", &[1.0, 0.5, 1.5]).unwrap() - 0.5).abs() < 1e-6);
        assert_eq!(
            m.format(),
            if name.ends_with("obj") {
                Format::Obj
            } else {
                Format::Gltf
            }
        );
    }
}

fn refused(bytes: &[u8], hint: &str) -> MeshError {
    read_bytes(bytes, Some(hint), DEFAULT_MAX_TRIANGLES).unwrap_err()
}

pub fn ascii_stl(v: &[Vec3], t: &[[u32; 3]]) -> Vec<u8> {
    let mut s = String::from("solid test\n");
    for tri in t {
        s += "facet normal 0 0 0\nouter loop\n";
        for &k in tri {
            let p = v[k as usize];
            s += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid test\n";
    s.into_bytes()
}

#[test]
fn bad_meshes_are_refused_with_counts_and_the_first_offender() {
    let (v, t) = box_mesh([0.0; 3], [1.0; 3]);
    // open edges: a box without one triangle
    let e = refused(&ascii_stl(&v, &t[1..]), "a.stl");
    assert_eq!(e.problem, Problem::OpenEdges);
    assert!(
        e.message.contains("3 open edges") && e.message.contains("the first at [0.5, 0.5, 0]"),
        "{e}"
    );
    // only a few triangles
    let e = refused(&ascii_stl(&v, &t[..2]), "a.stl");
    assert_eq!(e.problem, Problem::TooFew);
    assert!(e.message.contains("2 triangles"), "{e}");
    // NaN vertices
    let mut nan = v.clone();
    nan[3][1] = f64::NAN;
    let e = mesh(nan, t.clone()).unwrap_err();
    assert_eq!(e.problem, Problem::NonFinite);
    assert!(
        e.message
            .contains("1 vertices have a non-finite coordinate"),
        "{e}"
    );
    // non-manifold: a box with one face doubled
    let mut t2 = t.clone();
    t2.push(t[0]);
    t2.push([t[1][0], t[1][2], t[1][1]]);
    let e = mesh(v.clone(), t2).unwrap_err();
    assert_eq!(e.problem, Problem::NonManifold, "{e}");
    // inconsistent orientation: a_one_sided_surface_is_refused_for_its_orientation
    // degenerate triangles
    let (mut dv, dt) = box_mesh([0.0; 3], [1.0; 3]);
    dv[7] = dv[6];
    let e = mesh(dv, dt).unwrap_err();
    assert_eq!(e.problem, Problem::Degenerate, "{e}");
    assert!(e.message.contains("degenerate"), "{e}");
    // zero volume: a tetrahedron pressed flat (its fourth vertex in the
    // plane of the other three)
    let fv = vec![
        [0.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [0.0, 3.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    let ft = vec![[0, 1, 3], [1, 2, 3], [2, 0, 3], [0, 2, 1]];
    let e = mesh(fv, ft).unwrap_err();
    assert_eq!(e.problem, Problem::ZeroVolume, "{e}");
    assert!(e.message.contains("encloses no volume"), "{e}");
    // self-overlapping: two boxes pushed into each other
    let (v1, t1) = box_mesh([0.0; 3], [2.0; 3]);
    let (v2, t2) = box_mesh([1.0, 0.5, 0.5], [3.0, 1.5, 1.5]);
    let mut vv = v1;
    vv.extend(v2);
    let tt: Vec<[u32; 3]> = t1
        .iter()
        .copied()
        .chain(t2.iter().map(|t| t.map(|k| k + 8)))
        .collect();
    let e = mesh(vv, tt).unwrap_err();
    assert_eq!(e.problem, Problem::SelfIntersecting, "{e}");
    assert!(e.message.contains("pairs of triangles cross"), "{e}");
    // more triangles than the limit
    let e = read_bytes(&ascii_stl(&v, &t), Some("a.stl"), 6).unwrap_err();
    assert_eq!(e.problem, Problem::TooManyTriangles, "{e}");
}

#[test]
fn a_binary_stl_header_claiming_a_billion_triangles_is_refused_from_the_size() {
    let mut bytes = vec![0u8; 80];
    bytes.extend(1_000_000_000u32.to_le_bytes());
    bytes.extend(vec![0u8; 50 * 4]);
    let e = refused(&bytes, "big.stl");
    assert_eq!(e.problem, Problem::TooManyTriangles, "{e}");
    assert!(e.message.contains("1000000000"), "{e}");
    let e = read_bytes(&bytes, Some("big.stl"), 2_000_000_000).unwrap_err();
    assert_eq!(e.problem, Problem::Format, "{e}");
    assert!(e.message.contains("but the file has 284"), "{e}");
    // not a mesh at all
    assert_eq!(refused(b"hello", "x.txt").problem, Problem::Format);
    // a PLY header claiming more faces than its bytes
    let ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 900000000\nproperty list uchar int vertex_indices\nend_header\n";
    let e = refused(ply, "x.ply");
    assert_eq!(e.problem, Problem::Format, "{e}");
}

#[test]
fn a_one_sided_surface_is_refused_for_its_orientation() {
    // a torus grid whose seam is glued with a reflection: a Klein bottle
    // (immersed; its orientation is refused before any other check sees it)
    let (n, m) = (8usize, 6usize);
    let id = |i: usize, j: usize| -> u32 {
        let (i, j) = if i == n {
            (0, (m - j % m) % m)
        } else {
            (i, j % m)
        };
        (i * m + j) as u32
    };
    let mut v = Vec::new();
    for i in 0..n {
        for j in 0..m {
            let (u, w) = (
                2.0 * std::f64::consts::PI * i as f64 / n as f64,
                2.0 * std::f64::consts::PI * j as f64 / m as f64,
            );
            v.push([
                (3.0 + w.cos()) * u.cos(),
                (3.0 + w.cos()) * u.sin(),
                w.sin(),
            ]);
        }
    }
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..m {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let e = mesh(v, t).unwrap_err();
    assert_eq!(e.problem, Problem::Orientation, "{e}");
    assert!(e.message.contains("cannot be oriented"), "{e}");
}
