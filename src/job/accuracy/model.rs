//! The error model's data: each kind of network's measured error per scene
//! at a few resolutions (the rows of `cargo bench --bench accuracy`, which
//! prints them as this Rust).

/// One curve of the model: a kind of network, a scene, and the measured
/// (nodes across the length scale, |relative error|) points, coarse to fine.
pub struct Curve {
    pub network: &'static str,
    pub scene: &'static str,
    pub points: &'static [(f64, f64)],
}

/// The error model (docs/accuracy.md, `cargo bench --bench accuracy`: the
/// bench's resolution n per unit length times the bench shape's length
/// scale: 3 for the 12 x 3 x 3 uniaxial block, 1 for the 4 x 1 x 1
/// cantilever, 5 for the sphere of radius 5, 0.5 for the drying depth).
pub const MODEL: &[Curve] = &[
    Curve {
        network: "cubic node_centered eq20",
        scene: "uniaxial",
        points: &[
            (3.0, 2.960e-1),
            (6.0, 1.232e-1),
            (9.0, 7.814e-2),
            (12.0, 5.728e-2),
            (18.0, 3.738e-2),
            (24.0, 2.775e-2),
            (36.0, 1.833e-2),
            (48.0, 1.368e-2),
        ],
    },
    Curve {
        network: "cubic node_centered eq20",
        scene: "cantilever",
        points: &[
            (2.0, 7.551e-2),
            (3.0, 2.044e-2),
            (4.0, 5.516e-3),
            (6.0, 4.622e-3),
            (8.0, 8.088e-3),
            (12.0, 1.046e-2),
            (16.0, 1.121e-2),
        ],
    },
    Curve {
        network: "cubic node_centered eq20",
        scene: "cantilever_large",
        points: &[
            (2.0, 1.808e-1),
            (3.0, 1.271e-1),
            (4.0, 9.457e-2),
            (6.0, 5.955e-2),
            (8.0, 4.117e-2),
            (12.0, 2.223e-2),
            (16.0, 1.255e-2),
        ],
    },
    Curve {
        network: "cubic node_centered eq20",
        scene: "point_force",
        points: &[
            (5.0, 5.172e-1),
            (10.0, 4.037e-1),
            (15.0, 1.076e-1),
            (20.0, 9.736e-2),
            (30.0, 5.887e-2),
            (40.0, 4.201e-2),
        ],
    },
    Curve {
        network: "cubic node_centered eq20",
        scene: "drying",
        points: &[
            (0.5, 1.341e-3),
            (1.0, 2.609e-4),
            (1.5, 9.095e-4),
            (2.0, 4.714e-4),
            (3.0, 5.502e-4),
        ],
    },
    Curve {
        network: "cubic node_centered corrected",
        scene: "uniaxial",
        points: &[
            (3.0, 0.000e0),
            (6.0, 2.987e-5),
            (9.0, 2.943e-5),
            (12.0, 2.551e-5),
            (18.0, 1.904e-5),
            (24.0, 1.494e-5),
            (36.0, 1.034e-5),
            (48.0, 7.876e-6),
        ],
    },
    Curve {
        network: "cubic node_centered corrected",
        scene: "cantilever",
        points: &[
            (2.0, 5.578e-1),
            (3.0, 2.128e-1),
            (4.0, 1.128e-1),
            (6.0, 4.494e-2),
            (8.0, 2.134e-2),
            (12.0, 4.130e-3),
            (16.0, 2.115e-3),
        ],
    },
    Curve {
        network: "cubic node_centered corrected",
        scene: "cantilever_large",
        points: &[
            (2.0, 2.645e-2),
            (3.0, 4.553e-2),
            (4.0, 4.327e-2),
            (6.0, 3.259e-2),
            (8.0, 2.380e-2),
            (12.0, 1.255e-2),
            (16.0, 5.949e-3),
        ],
    },
    Curve {
        network: "cubic node_centered corrected",
        scene: "point_force",
        points: &[
            (5.0, 6.362e-1),
            (10.0, 4.022e-1),
            (15.0, 7.270e-2),
            (20.0, 5.182e-2),
            (30.0, 2.678e-2),
            (40.0, 1.648e-2),
        ],
    },
    Curve {
        network: "cubic node_centered corrected",
        scene: "drying",
        points: &[
            (0.5, 1.611e-3),
            (1.0, 2.995e-4),
            (1.5, 9.721e-4),
            (2.0, 4.999e-4),
            (3.0, 5.710e-4),
        ],
    },
    Curve {
        network: "cubic corner",
        scene: "uniaxial",
        points: &[
            (3.0, 6.661e-16),
            (6.0, 1.443e-15),
            (9.0, 1.259e-13),
            (12.0, 8.438e-15),
            (18.0, 1.135e-12),
            (24.0, 1.821e-11),
            (36.0, 8.176e-11),
            (48.0, 1.266e-11),
        ],
    },
    Curve {
        network: "cubic corner",
        scene: "cantilever",
        points: &[
            (1.0, 4.764e-1),
            (2.0, 2.118e-1),
            (3.0, 1.163e-1),
            (4.0, 7.512e-2),
            (6.0, 4.196e-2),
            (8.0, 2.931e-2),
            (12.0, 1.975e-2),
            (16.0, 1.622e-2),
        ],
    },
    Curve {
        network: "cubic corner",
        scene: "cantilever_large",
        points: &[
            (1.0, 2.711e-1),
            (2.0, 8.404e-2),
            (3.0, 3.310e-2),
            (4.0, 1.287e-2),
            (6.0, 2.828e-3),
            (8.0, 8.715e-3),
            (12.0, 1.317e-2),
            (16.0, 1.483e-2),
        ],
    },
    Curve {
        network: "cubic corner",
        scene: "point_force",
        points: &[
            (5.0, 1.023e0),
            (10.0, 4.040e-1),
            (15.0, 7.540e-2),
            (20.0, 4.719e-2),
            (30.0, 2.653e-2),
            (40.0, 1.706e-2),
        ],
    },
    Curve {
        network: "cubic corner",
        scene: "drying",
        points: &[
            (0.5, 4.978e-3),
            (1.0, 8.072e-4),
            (1.5, 1.453e-3),
            (2.0, 7.511e-4),
            (3.0, 7.361e-4),
        ],
    },
    Curve {
        network: "random set A eq20",
        scene: "uniaxial",
        points: &[(3.0, 2.638e-1), (6.0, 7.748e-2), (12.0, 8.696e-2)],
    },
    Curve {
        network: "random set A eq20",
        scene: "cantilever",
        points: &[(2.0, 7.177e-1), (4.0, 4.387e-1)],
    },
    Curve {
        network: "random set A eq20",
        scene: "cantilever_large",
        points: &[(2.0, 7.435e-2), (4.0, 1.086e-1)],
    },
    Curve {
        network: "random set A eq20",
        scene: "point_force",
        points: &[(5.0, 7.826e-1), (10.0, 4.960e-1), (20.0, 1.839e-1)],
    },
    Curve {
        network: "random set A eq20",
        scene: "drying",
        points: &[(0.5, 2.744e-1), (1.0, 1.735e-1), (2.0, 1.589e-1)],
    },
    Curve {
        network: "random set A corrected homogenized",
        scene: "uniaxial",
        points: &[(3.0, 3.237e-1), (6.0, 4.167e-2), (12.0, 1.045e-2)],
    },
    Curve {
        network: "random set A corrected homogenized",
        scene: "cantilever",
        points: &[(2.0, 7.466e-1), (4.0, 2.532e-1)],
    },
    Curve {
        network: "random set A corrected homogenized",
        scene: "cantilever_large",
        points: &[(2.0, 7.759e-2), (4.0, 6.576e-2)],
    },
    Curve {
        network: "random set A corrected homogenized",
        scene: "point_force",
        points: &[(5.0, 8.841e-1), (10.0, 4.906e-1), (20.0, 1.982e-1)],
    },
    Curve {
        network: "random set A corrected homogenized",
        scene: "drying",
        points: &[(0.5, 2.742e-1), (1.0, 1.803e-1), (2.0, 1.658e-1)],
    },
];
