//! The trees the criterion benches share (`benches/tree.rs`, `benches/mass_fit.rs`): each bench target is a
//! crate of its own, so they take this module by `mod trees;`.

use hoprs::dynamics::tree::{JointKind, Link, PlanarTree, TreeJoint};

/// A hinge about the plane's normal at `anchor`, below `parent` (`None`: the base).
pub fn hinge(parent: Option<usize>, anchor: [f64; 2]) -> TreeJoint {
    TreeJoint {
        parent,
        kind: JointKind::Hinge { anchor, sign: 1.0 },
    }
}

/// A rigid link of `mass`, `inertia` about its centre, and its centre at `centre`.
pub fn link(mass: f64, inertia: f64, centre: [f64; 2]) -> Link {
    Link {
        mass,
        inertia,
        centre,
    }
}

/// A quadruped shaped like `examples/quadruped.xml`, in the plane's `(z, x)`: a torso, two hips, two knees.
pub fn quadruped() -> PlanarTree {
    PlanarTree::new(
        vec![
            hinge(None, [-0.05, 0.22]),
            hinge(Some(0), [-0.25, 0.22]),
            hinge(None, [-0.05, -0.22]),
            hinge(Some(2), [-0.25, -0.22]),
        ],
        vec![
            link(10.0, 0.22, [0.0, 0.0]),
            link(1.2, 0.005, [-0.15, 0.22]),
            link(0.4, 0.0014, [-0.35, 0.22]),
            link(1.2, 0.005, [-0.15, -0.22]),
            link(0.4, 0.0014, [-0.35, -0.22]),
        ],
    )
    .unwrap()
}
