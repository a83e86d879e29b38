//! The given networks' unit tests.

use super::*;

fn square() -> GivenData {
    GivenData {
        dim: 2,
        pos: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        springs: vec![[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]],
        ..GivenData::default()
    }
}

const INLINE: Fields = Fields {
    root: "network",
    per_array: true,
};

#[test]
fn checks_name_the_field_the_count_and_the_first_offender() {
    assert!(square().check(&INLINE).is_ok());
    let mut d = square();
    d.springs.push([1, 9]);
    d.springs.push([2, 7]);
    let e = d.check(&INLINE).unwrap_err();
    assert_eq!(e.field(), Some("network.springs"));
    assert!(e.message().contains("2 of 7 springs"), "{e}");
    assert!(e.message().contains("springs[5] = [1, 9]"), "{e}");
    let mut d = square();
    d.springs.push([2, 2]);
    assert!(d
        .check(&INLINE)
        .unwrap_err()
        .message()
        .contains("to itself"));
    let mut d = square();
    d.springs.push([2, 0]);
    let e = d.check(&INLINE).unwrap_err();
    assert!(
        e.message()
            .contains("springs[5] = [2, 0] repeats springs[4]"),
        "{e}"
    );
    let mut d = square();
    d.pos[3] = [0.0, 0.0, 0.0];
    assert!(d
        .check(&INLINE)
        .unwrap_err()
        .message()
        .contains("zero length"));
    let mut d = square();
    d.pos[1][1] = f64::NAN;
    let e = d.check(&INLINE).unwrap_err();
    assert_eq!(e.field(), Some("network.nodes"));
    assert!(e.message().contains("nodes[1]"), "{e}");
    let mut d = square();
    d.spring_constants = Some(vec![1.0, 1.0, f64::INFINITY, 1.0, 1.0]);
    let e = d.check(&INLINE).unwrap_err();
    assert_eq!(e.field(), Some("network.spring_constants"));
    let mut d = square();
    d.masses = Some(vec![1.0]);
    let e = d.check(&INLINE).unwrap_err();
    assert_eq!(e.field(), Some("network.masses"));
    assert!(e.message().contains("4 nodes"), "{e}");
    let file = Fields {
        root: "network.file",
        per_array: false,
    };
    let mut d = square();
    d.rest_lengths = Some(vec![1.0, 0.0, 1.0, 1.0, 1.0]);
    let e = d.check(&file).unwrap_err();
    assert_eq!(e.field(), Some("network.file"));
    assert!(e.message().contains("`rest_lengths`"), "{e}");
}

#[test]
fn hulls_measure_boxes_and_squares() {
    let mut cube = Vec::new();
    for x in 0..4 {
        for y in 0..3 {
            for z in 0..3 {
                cube.push([x as f64, y as f64, z as f64]);
            }
        }
    }
    let v = hull_measure(3, &cube).unwrap();
    assert!((v - 12.0).abs() < 1e-9, "{v}");
    let sq = square().pos;
    assert!((hull_measure(2, &sq).unwrap() - 1.0).abs() < 1e-15);
    assert_eq!(hull_measure(2, &sq[..2]), None);
    let flat: Vec<Vec3> = cube.iter().filter(|p| p[2] == 0.0).copied().collect();
    assert_eq!(hull_measure(3, &flat), None);
}

#[test]
fn a_network_of_given_data_keeps_it_and_fingerprints_it() {
    let d = square();
    let net = d.network(1.0, 2.0);
    assert_eq!(net.springs.i, vec![0, 1, 2, 0, 0]);
    assert_eq!(net.springs.j, vec![1, 2, 3, 3, 2]);
    assert_eq!(net.springs.rest[4], 2f64.sqrt());
    assert_eq!(net.mass, vec![0.5; 4]);
    let a = fingerprint(&net, false);
    let mut other = net.clone();
    other.springs.k[0] = f64::from_bits(1f64.to_bits() + 1);
    assert_ne!(fingerprint(&other, false), a);
    assert_eq!(fingerprint(&net.clone(), false), a);
    assert_ne!(fingerprint(&net, true), a);
    assert_eq!(a.len(), 64);
}
