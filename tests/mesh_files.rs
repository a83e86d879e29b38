//! Given networks from mesh files through `msm run`: a box of tetrahedra
//! written here in each format (Gmsh MSH 4.1 ASCII and binary, TetGen
//! `.node` + `.ele`, VTU ASCII, inline base64 and appended raw zlib) reads
//! as the same network, with identical moduli; the
//! Born tensor equals a sum over the edge list computed here; a box of
//! hexahedra in VTU gets its edges and face diagonals; the `springs`
//! choice and bad files are refused naming the field and the reason.
//! Files other tools wrote (tests/data/networks/make.py: gmsh, meshio, VTK,
//! LAMMPS' write_data) read with the counts, volume and moduli they stand
//! for.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use base64::Engine;
use serde_json::{json, Value};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("msm-meshfiles-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `msm run` on a job written as `dir/name`: exit code and output.
fn outcome(dir: &Path, name: &str, job: &Value) -> (Option<i32>, Value) {
    let path = dir.join(name);
    std::fs::write(&path, job.to_string()).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_msm"))
        .args(["run", "-q", "--compact"])
        .arg(&path)
        .output()
        .unwrap();
    let v = serde_json::from_slice(&res.stdout).unwrap_or_else(|_| {
        panic!(
            "{}\n{}",
            String::from_utf8_lossy(&res.stdout),
            String::from_utf8_lossy(&res.stderr)
        )
    });
    (res.status.code(), v)
}

fn run(dir: &Path, file: &str, springs: Option<&str>) -> Value {
    let (code, v) = outcome(dir, &format!("{file}.json"), &job(file, springs));
    assert_eq!(code, Some(0), "{file}: {v}");
    v
}

fn job(file: &str, springs: Option<&str>) -> Value {
    let mut network = json!({"kind": "given", "file": file});
    if let Some(s) = springs {
        network["springs"] = json!(s);
    }
    json!({
        "network": network,
        "shape": {"kind": "box", "size": [4, 1, 1]},
        "material": {"youngs_modulus": 10},
        "scenes": [{"kind": "moduli"}],
    })
}

const CELLS: [usize; 3] = [8, 2, 2];
const H: f64 = 0.5;

/// The grid's nodes, v = x + 5 (y + 3 z).
fn nodes() -> Vec<[f64; 3]> {
    let [a, b, c] = CELLS.map(|n| n + 1);
    let mut p = Vec::new();
    for z in 0..c {
        for y in 0..b {
            for x in 0..a {
                p.push([H * x as f64, H * y as f64, H * z as f64]);
            }
        }
    }
    p
}

/// Each cell's corners in VTK order (bottom face counter-clockwise, then
/// the top).
fn hexes() -> Vec<[usize; 8]> {
    let [a, b, _] = CELLS.map(|n| n + 1);
    let id = |x: usize, y: usize, z: usize| x + a * (y + b * z);
    let mut h = Vec::new();
    for z in 0..CELLS[2] {
        for y in 0..CELLS[1] {
            for x in 0..CELLS[0] {
                h.push([
                    id(x, y, z),
                    id(x + 1, y, z),
                    id(x + 1, y + 1, z),
                    id(x, y + 1, z),
                    id(x, y, z + 1),
                    id(x + 1, y, z + 1),
                    id(x + 1, y + 1, z + 1),
                    id(x, y + 1, z + 1),
                ]);
            }
        }
    }
    h
}

/// Each cell in six tetrahedra around its diagonal 0-6 (the same in every
/// cell, so the faces match).
fn tets() -> Vec<[usize; 4]> {
    let split = [
        [0, 1, 2, 6],
        [0, 2, 3, 6],
        [0, 3, 7, 6],
        [0, 7, 4, 6],
        [0, 4, 5, 6],
        [0, 5, 1, 6],
    ];
    hexes()
        .iter()
        .flat_map(|h| split.map(|t| t.map(|c| h[c])))
        .collect()
}

/// Node tags in the MSH files: sparse, not from 1, written in reverse.
fn tag(v: usize) -> usize {
    7 + 3 * v
}

fn msh_ascii(p: &[[f64; 3]], t: &[[usize; 4]]) -> Vec<u8> {
    let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    s += "$PhysicalNames\n1\n3 1 \"box\"\n$EndPhysicalNames\n";
    s += &format!(
        "$Nodes\n1 {n} {} {}\n3 1 0 {n}\n",
        tag(0),
        tag(p.len() - 1),
        n = p.len()
    );
    for v in (0..p.len()).rev() {
        s += &format!("{}\n", tag(v));
    }
    for v in (0..p.len()).rev() {
        s += &format!("{:?} {:?} {:?}\n", p[v][0], p[v][1], p[v][2]);
    }
    // a boundary triangle to skip, then the tetrahedra
    s += &format!(
        "$EndNodes\n$Elements\n2 {} 1 {}\n2 1 2 1\n1 {} {} {}\n",
        t.len() + 1,
        t.len() + 1,
        tag(0),
        tag(1),
        tag(5)
    );
    s += &format!("3 1 4 {}\n", t.len());
    for (e, c) in t.iter().enumerate() {
        s += &format!(
            "{} {} {} {} {}\n",
            e + 2,
            tag(c[0]),
            tag(c[1]),
            tag(c[2]),
            tag(c[3])
        );
    }
    s += "$EndElements\n";
    s.into_bytes()
}

fn msh_binary(p: &[[f64; 3]], t: &[[usize; 4]]) -> Vec<u8> {
    let mut b: Vec<u8> = b"$MeshFormat\n4.1 1 8\n".to_vec();
    b.extend(1i32.to_le_bytes());
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    let z = |b: &mut Vec<u8>, x: usize| b.extend((x as u64).to_le_bytes());
    let i = |b: &mut Vec<u8>, x: i32| b.extend(x.to_le_bytes());
    for x in [1, p.len(), tag(0), tag(p.len() - 1)] {
        z(&mut b, x);
    }
    i(&mut b, 3);
    i(&mut b, 1);
    i(&mut b, 0);
    z(&mut b, p.len());
    for v in 0..p.len() {
        z(&mut b, tag(v));
    }
    for q in p {
        for x in q {
            b.extend(x.to_le_bytes());
        }
    }
    b.extend(b"\n$EndNodes\n$Elements\n");
    for x in [1, t.len(), 1, t.len()] {
        z(&mut b, x);
    }
    i(&mut b, 3);
    i(&mut b, 1);
    i(&mut b, 4);
    z(&mut b, t.len());
    for (e, c) in t.iter().enumerate() {
        z(&mut b, e + 1);
        for &v in c {
            z(&mut b, tag(v));
        }
    }
    b.extend(b"\n$EndElements\n");
    b
}

fn tetgen(dir: &Path, p: &[[f64; 3]], t: &[[usize; 4]]) {
    let mut node = format!("# the box\n{} 3 1 1\n", p.len());
    for (v, q) in p.iter().enumerate() {
        node += &format!("{} {:?} {:?} {:?} 0.5 1\n", v + 1, q[0], q[1], q[2]);
    }
    let mut ele = format!("{} 4 1\n", t.len());
    for (e, c) in t.iter().enumerate() {
        ele += &format!(
            "{} {} {} {} {} 1 # region\n",
            e + 1,
            c[0] + 1,
            c[1] + 1,
            c[2] + 1,
            c[3] + 1
        );
    }
    std::fs::write(dir.join("box.node"), node).unwrap();
    std::fs::write(dir.join("box.ele"), ele).unwrap();
}

/// How a VTU's data arrays are written.
#[derive(Clone, Copy)]
enum Vtu {
    Ascii,
    /// Inline base64, header and data encoded apart (VTK's way), Float32.
    Base64,
    /// Appended raw, zlib blocks, UInt64 headers.
    AppendedZlib,
}

fn vtu(p: &[[f64; 3]], cells: &[Vec<usize>], kind: u8, how: Vtu) -> Vec<u8> {
    let conn: Vec<i64> = cells.iter().flatten().map(|&v| v as i64).collect();
    let offsets: Vec<i64> = cells
        .iter()
        .scan(0, |s, c| {
            *s += c.len() as i64;
            Some(*s)
        })
        .collect();
    let xyz: Vec<f64> = p.iter().flatten().copied().collect();
    let types = vec![kind; cells.len()];
    let b64 = base64::engine::general_purpose::STANDARD;
    let mut appended: Vec<u8> = Vec::new();
    let mut array = |name: &str, ty: &str, comps: usize, ascii: String, bytes: Vec<u8>| -> String {
        let head =
            format!("<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"");
        match how {
            Vtu::Ascii => format!("{head} format=\"ascii\">\n{ascii}\n</DataArray>\n"),
            Vtu::Base64 => format!(
                "{head} format=\"binary\">\n{}{}\n</DataArray>\n",
                b64.encode((bytes.len() as u32).to_le_bytes()),
                b64.encode(&bytes)
            ),
            Vtu::AppendedZlib => {
                let offset = appended.len();
                // blocks of 64 bytes, the last one shorter
                let chunks: Vec<&[u8]> = bytes.chunks(64).collect();
                let last = bytes.len() % 64;
                let mut header = vec![chunks.len() as u64, 64, last as u64];
                let mut data = Vec::new();
                for c in &chunks {
                    let mut e =
                        flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                    e.write_all(c).unwrap();
                    let z = e.finish().unwrap();
                    header.push(z.len() as u64);
                    data.extend(z);
                }
                for h in header {
                    appended.extend(h.to_le_bytes());
                }
                appended.extend(data);
                format!("{head} format=\"appended\" offset=\"{offset}\"/>\n")
            }
        }
    };
    let join = |v: Vec<String>| v.join(" ");
    let points = match how {
        Vtu::Base64 => array(
            "Points",
            "Float32",
            3,
            String::new(),
            xyz.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect(),
        ),
        _ => array(
            "Points",
            "Float64",
            3,
            join(xyz.iter().map(|x| format!("{x:?}")).collect()),
            xyz.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ),
    };
    let c = array(
        "connectivity",
        "Int64",
        1,
        join(conn.iter().map(|x| x.to_string()).collect()),
        conn.iter().flat_map(|x| x.to_le_bytes()).collect(),
    );
    let o = array(
        "offsets",
        "Int32",
        1,
        join(offsets.iter().map(|x| x.to_string()).collect()),
        offsets
            .iter()
            .flat_map(|&x| (x as i32).to_le_bytes())
            .collect(),
    );
    let t = array(
        "types",
        "UInt8",
        1,
        join(types.iter().map(|x| x.to_string()).collect()),
        types.clone(),
    );
    let (header, compressor) = match how {
        Vtu::AppendedZlib => ("UInt64", " compressor=\"vtkZLibDataCompressor\""),
        _ => ("UInt32", ""),
    };
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<!-- written by a test -->\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{header}\"{compressor}>\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n<PointData></PointData>\n<Points>\n{points}</Points>\n<Cells>\n{c}{o}{t}</Cells>\n</Piece>\n</UnstructuredGrid>\n",
        p.len(),
        cells.len()
    )
    .into_bytes();
    if let Vtu::AppendedZlib = how {
        s.extend(b"<AppendedData encoding=\"raw\">\n_");
        s.extend(&appended);
        s.extend(b"\n</AppendedData>\n");
    }
    s.extend(b"</VTKFile>\n");
    s
}

/// The Born tensor C_abcd = (1/V) sum k L^2 n_a n_b n_c n_d over the
/// springs `edges` (k = `k`), in Voigt order.
fn born(p: &[[f64; 3]], edges: &[(usize, usize)], k: f64, volume: f64) -> [[f64; 6]; 6] {
    let voigt = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
    let mut c = [[0.0f64; 6]; 6];
    for &(i, j) in edges {
        let d: Vec<f64> = (0..3).map(|x| p[j][x] - p[i][x]).collect();
        let l2: f64 = d.iter().map(|x| x * x).sum();
        for (a, &(x, y)) in voigt.iter().enumerate() {
            for (b, &(u, w)) in voigt.iter().enumerate() {
                c[a][b] += k * d[x] * d[y] * d[u] * d[w] / l2 / volume;
            }
        }
    }
    c
}

fn edges_of(cells: &[Vec<usize>], pairs: &[[usize; 2]]) -> Vec<(usize, usize)> {
    let mut e = std::collections::BTreeSet::new();
    for c in cells {
        for [a, b] in pairs {
            e.insert((c[*a].min(c[*b]), c[*a].max(c[*b])));
        }
    }
    e.into_iter().collect()
}

fn check_born(v: &Value, p: &[[f64; 3]], edges: &[(usize, usize)]) {
    let k = v["material"]["spring_constant"].as_f64().unwrap();
    let c = born(p, edges, k, 4.0);
    let got = &v["scenes"][0]["elastic_tensor"];
    for a in 0..6 {
        for b in 0..6 {
            let x = got[a][b].as_f64().unwrap();
            assert!(
                (x - c[a][b]).abs() < 1e-9 * (1.0 + c[a][b].abs()),
                "C[{a}][{b}] = {x}, {}",
                c[a][b]
            );
        }
    }
}

const TET_EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

#[test]
fn a_box_of_tetrahedra_reads_the_same_from_every_format() {
    let dir = temp_dir("tets");
    let p = nodes();
    let t = tets();
    let cells: Vec<Vec<usize>> = t.iter().map(|c| c.to_vec()).collect();
    std::fs::write(dir.join("box.msh"), msh_ascii(&p, &t)).unwrap();
    std::fs::write(dir.join("box-binary.msh"), msh_binary(&p, &t)).unwrap();
    tetgen(&dir, &p, &t);
    std::fs::write(dir.join("box.vtu"), vtu(&p, &cells, 10, Vtu::Ascii)).unwrap();
    std::fs::write(dir.join("box-base64.vtu"), vtu(&p, &cells, 10, Vtu::Base64)).unwrap();
    std::fs::write(
        dir.join("box-appended.vtu"),
        vtu(&p, &cells, 10, Vtu::AppendedZlib),
    )
    .unwrap();
    let reference = run(&dir, "box.msh", None);
    let g = &reference["given"];
    assert_eq!(g["format"], "msh");
    assert_eq!(g["volume_source"], "tetrahedra");
    assert!((g["volume"].as_f64().unwrap() - 4.0).abs() < 1e-12, "{g}");
    assert_eq!(g["cells"]["tetrahedra"], t.len());
    assert_eq!(g["cells"]["hexahedra"], 0);
    assert_eq!(g["cells"]["skipped"]["triangles (type 2)"], 1);
    let edges = edges_of(&cells, &TET_EDGES);
    assert_eq!(g["springs"], edges.len());
    check_born(&reference, &p, &edges);
    for (file, format) in [
        ("box-binary.msh", "msh"),
        ("box.node", "tetgen"),
        ("box.ele", "tetgen"),
        ("box.vtu", "vtu"),
        ("box-base64.vtu", "vtu"),
        ("box-appended.vtu", "vtu"),
    ] {
        let v = run(&dir, file, None);
        assert_eq!(v["given"]["format"], format, "{file}");
        // the same network to the bit, so the same moduli and results
        assert_eq!(v["given"]["fingerprint"], g["fingerprint"], "{file}");
        assert_eq!(
            v["scenes"][0]["elastic_tensor"], reference["scenes"][0]["elastic_tensor"],
            "{file}"
        );
        assert_eq!(
            v["scenes"][1]["youngs_modulus"], reference["scenes"][1]["youngs_modulus"],
            "{file}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_box_of_hexahedra_gets_its_edges_and_face_diagonals() {
    let dir = temp_dir("hexes");
    let p = nodes();
    let cells: Vec<Vec<usize>> = hexes().iter().map(|c| c.to_vec()).collect();
    std::fs::write(dir.join("hex.vtu"), vtu(&p, &cells, 12, Vtu::Ascii)).unwrap();
    std::fs::write(
        dir.join("hex-appended.vtu"),
        vtu(&p, &cells, 12, Vtu::AppendedZlib),
    )
    .unwrap();
    let v = run(&dir, "hex.vtu", None);
    let g = &v["given"];
    assert_eq!(g["format"], "vtu");
    assert_eq!(g["cells"]["hexahedra"], cells.len());
    assert_eq!(g["volume_source"], "tetrahedra");
    assert!((g["volume"].as_f64().unwrap() - 4.0).abs() < 1e-12, "{g}");
    let mut pairs: Vec<[usize; 2]> = vec![
        [0, 1],
        [1, 2],
        [2, 3],
        [3, 0],
        [4, 5],
        [5, 6],
        [6, 7],
        [7, 4],
        [0, 4],
        [1, 5],
        [2, 6],
        [3, 7],
    ];
    let edges_only = edges_of(&cells, &pairs);
    pairs.extend([
        [0, 2],
        [1, 3],
        [4, 6],
        [5, 7],
        [0, 5],
        [1, 4],
        [1, 6],
        [2, 5],
        [2, 7],
        [3, 6],
        [3, 4],
        [0, 7],
    ]);
    let edges = edges_of(&cells, &pairs);
    assert_eq!(g["springs"], edges.len());
    check_born(&v, &p, &edges);
    let same = run(&dir, "hex-appended.vtu", Some("edges+face_diagonals"));
    assert_eq!(same["given"]["fingerprint"], g["fingerprint"]);
    assert_eq!(
        same["scenes"][0]["elastic_tensor"],
        v["scenes"][0]["elastic_tensor"]
    );
    // edges only: allowed, and the result says the network is floppy
    let (code, floppy) = outcome(&dir, "edges.json", &{
        let mut j = job("hex.vtu", Some("edges"));
        j["scenes"] = json!([{"kind": "moduli"}]);
        j
    });
    assert_eq!(code, Some(0), "{floppy}");
    assert_eq!(floppy["given"]["springs"], edges_only.len());
    let notes = floppy["given"]["notes"].to_string();
    assert!(notes.contains("floppy"), "{notes}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_springs_choice_is_for_mesh_files_only() {
    let dir = temp_dir("choice");
    let p = nodes();
    let t = tets();
    std::fs::write(dir.join("box.msh"), msh_ascii(&p, &t)).unwrap();
    let refused = |job: Value| {
        let (code, v) = outcome(&dir, "bad.json", &job);
        assert_eq!(code, Some(2), "{v}");
        (
            v["error"]["field"].as_str().unwrap().to_string(),
            v["error"]["message"].as_str().unwrap().to_string(),
        )
    };
    let (f, m) = refused(json!({
        "network": {"kind": "given", "nodes": [[0, 0, 0], [1, 0, 0]], "springs": "edges"},
        "material": {}, "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(f, "network.springs");
    assert!(m.contains("mesh `file`"), "{m}");
    let (f, m) = refused(json!({
        "network": {"kind": "given", "file": "box.msh", "springs": [[0, 1]]},
        "material": {}, "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(f, "network.springs");
    assert!(m.contains("the file's"), "{m}");
    let (f, m) = refused(json!({
        "network": {"kind": "given", "file": "box.msh", "springs": "faces"},
        "material": {}, "scenes": [{"kind": "moduli"}],
    }));
    assert!(f.starts_with("network"), "{f}: {m}");
    // a truncated file, refused with where
    let full = msh_ascii(&p, &t);
    std::fs::write(dir.join("cut.msh"), &full[..full.len() / 2]).unwrap();
    let (f, m) = refused(json!({
        "network": {"kind": "given", "file": "cut.msh"},
        "material": {}, "scenes": [{"kind": "moduli"}],
    }));
    assert_eq!(f, "network.file");
    assert!(m.contains("truncated"), "{m}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The fixtures other tools wrote (tests/data/networks/make.py: gmsh,
/// meshio, VTK and LAMMPS), copied beside a job.
fn fixture(dir: &Path, name: &str) {
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/networks");
    std::fs::copy(from.join(name), dir.join(name)).unwrap();
}

#[test]
fn meshes_written_by_gmsh_meshio_and_vtk_read_as_one_network() {
    // gmsh's box (MSH 4.1 ASCII and binary, its points, lines and surface
    // triangles saved with the tetrahedra and skipped), and the same
    // tetrahedra written by meshio (VTU binary zlib, TetGen) and VTK (VTU
    // appended base64, UInt32 headers): the same counts, volume and Born
    // tensor. Not the same fingerprint: gmsh's ASCII prints 16 digits, not
    // the 17 that give a double back, and meshio's and VTK's files hold the
    // nodes the tetrahedra use, without gmsh's unused ones
    let dir = temp_dir("other-tools");
    for f in [
        "box.msh",
        "box-binary.msh",
        "box-meshio.vtu",
        "box-vtk.vtu",
        "box.node",
        "box.ele",
    ] {
        fixture(&dir, f);
    }
    let run3 = |file: &str| {
        let job = json!({
            "network": {"kind": "given", "file": file},
            "shape": {"kind": "box", "size": [3, 1, 1]},
            "material": {"youngs_modulus": 10},
            "scenes": [{"kind": "moduli"}],
        });
        let (code, v) = outcome(&dir, &format!("{file}.json"), &job);
        assert_eq!(code, Some(0), "{file}: {v}");
        v
    };
    let first = run3("box.msh");
    let g = &first["given"];
    assert_eq!(g["format"], "msh", "{g}");
    assert_eq!(g["cells"]["tetrahedra"], 780, "{g}");
    assert_eq!(g["volume_source"], "tetrahedra", "{g}");
    let skipped = &g["cells"]["skipped"];
    assert_eq!(skipped["triangles (type 2)"], 456, "{g}");
    assert!((g["volume"].as_f64().unwrap() - 3.0).abs() < 1e-9, "{g}");
    let tensor = |v: &Value| -> Vec<f64> {
        let c = &v["scenes"][0]["elastic_tensor"];
        (0..36).map(|i| c[i / 6][i % 6].as_f64().unwrap()).collect()
    };
    let want = tensor(&first);
    for (file, format) in [
        ("box-binary.msh", "msh"),
        ("box-meshio.vtu", "vtu"),
        ("box-vtk.vtu", "vtu"),
        ("box.node", "tetgen"),
    ] {
        let v = run3(file);
        let h = &v["given"];
        assert_eq!(h["format"], format, "{file}: {h}");
        for key in ["nodes", "springs"] {
            assert_eq!(h[key], g[key], "{file}: {key}");
        }
        assert_eq!(h["cells"]["tetrahedra"], 780, "{file}");
        assert!((h["volume"].as_f64().unwrap() - 3.0).abs() < 1e-9, "{file}");
        for (a, b) in tensor(&v).iter().zip(&want) {
            assert!((a - b).abs() < 1e-9 * 10.0, "{file}: {a} against {b}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_data_file_written_by_lammps_reads_with_its_harmonic_bonds() {
    // write_data of a simple cubic lattice, 4 x 3 x 3 atoms of mass 0.5,
    // nearest-neighbour bonds (harmonic K = 25, r0 = 1) and face-diagonal
    // ones (K = 12.5, r0 = 1.41421 as LAMMPS prints it), with its Pair
    // Coeffs and Velocities sections
    let dir = temp_dir("lammps-made");
    fixture(&dir, "lattice.data");
    let job = json!({
        "network": {"kind": "given", "file": "lattice.data"},
        "shape": {"kind": "box", "size": [4, 3, 3]},
        "material": {},
        "scenes": [{"kind": "moduli"}],
    });
    let (code, v) = outcome(&dir, "lattice.json", &job);
    assert_eq!(code, Some(0), "{v}");
    let g = &v["given"];
    assert_eq!(g["format"], "lammps", "{g}");
    assert_eq!(g["nodes"], 36, "{g}");
    // 27 + 24 + 24 axis bonds, and 2 per face of every unit square
    let squares = 3 * 2 * 3 + 3 * 3 * 2 + 4 * 2 * 2;
    assert_eq!(g["springs"], 75 + 2 * squares, "{g}");
    let notes = g["notes"].to_string();
    assert!(notes.contains("Velocities"), "{notes}");
    assert_eq!(g["volume_source"], "shape", "{g}");
    // the Born tensor C = (1/V) sum k r0^2 n n n n: each harmonic bond
    // K (r - r0)^2 a spring of k = 2K at its rest length as the file
    // prints it, V the box's 36. Bonds along x: 27; face diagonals in the
    // xy and xz planes 36 each, in yz 32; each diagonal's n_x^4 = 1/4
    // (1.41421: what LAMMPS printed, not sqrt 2)
    let r0: f64 = "1.41421".parse().unwrap();
    let (k1, k2, r2) = (50.0, 25.0, r0 * r0);
    let c = &v["scenes"][0]["elastic_tensor"];
    let at = |p: usize, q: usize| c[p][q].as_f64().unwrap();
    let c11 = (27.0 * k1 + 72.0 * k2 * r2 / 4.0) / 36.0;
    let c22 = (24.0 * k1 + 68.0 * k2 * r2 / 4.0) / 36.0;
    let c12 = 36.0 * k2 * r2 / 4.0 / 36.0;
    for (got, want) in [
        (at(0, 0), c11),
        (at(1, 1), c22),
        (at(0, 1), c12),
        (at(5, 5), c12),
    ] {
        assert!((got / want - 1.0).abs() < 1e-12, "{got} against {want}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
