//! The command line's value enums: clap's derive on mirrors of the library's enums (the
//! library knows nothing of clap), each mapped onto the library's type.

use isolate::dataset::{AppearanceMode, RleFormat};
use isolate::episode::LostPolicy;
use isolate::gpu::AdapterChoice;
use isolate::planner::PlannerKind;
use isolate::scene::generate::Pattern;
use isolate::scene::suite::{Families, Tier};

/// A mirror of a library enum as a clap value enum, with `From` into the library's type.
macro_rules! value_enum {
    ($(#[$meta:meta])* $name:ident for $lib:ident { $($(#[$vmeta:meta])* $variant:ident,)+ }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
        pub enum $name {
            $($(#[$vmeta])* $variant,)+
        }

        impl From<$name> for $lib {
            fn from(v: $name) -> $lib {
                match v {
                    $($name::$variant => $lib::$variant,)+
                }
            }
        }
    };
}

value_enum! {
    /// A built-in planner.
    PlannerArg for PlannerKind {
        /// The paper's rule (its section 3, Fig. 1-3).
        Paper,
        /// One object at a time, straight over the nearest border.
        Naive,
        /// Ours: candidate pushes scored by simulation in a proxy world built from perception.
        Lookahead,
    }
}

value_enum! {
    /// A tier of the scene suite.
    TierArg for Tier {
        /// Fewer bricks (8-18), gaps of a few millimetres, stacks of two.
        Moderate,
        /// 16-28 bricks packed tight, touching shells, towers of three, more distractors.
        Hard,
    }
}

value_enum! {
    /// Which families a suite rotates through.
    FamiliesArg for Families {
        /// The nine the published suite figures were measured on: dense, shell-border,
        /// shell-corner, tower, rows, far-edge, mixed-sizes, tinted, robot-moved.
        Classic,
        /// Seven harder ones, in a rotation of their own: double-ring, walled-border,
        /// tower-four, crowd, robot-side, walls-2x4, far-corners.
        Grown,
    }
}

value_enum! {
    /// A random scene's pattern.
    PatternArg for Pattern {
        /// Noise spread evenly over the workspace.
        Uniform,
        /// Noise densest around the object of interest, thinning outwards.
        Radial,
        /// Noise in two to four tight clusters, one of them near the object of interest.
        Clusters,
        /// Noise in stacks of two and three around the object of interest.
        Stacks,
    }
}

value_enum! {
    /// What happens to a lost object.
    LostPolicyArg for LostPolicy {
        /// As in the paper: the lost object (the noise brick nearest the push's target, out
        /// of the gripper's reach) is removed by hand.
        Remove,
        /// Leave it where it is.
        Keep,
    }
}

value_enum! {
    /// Which adapter renders.
    AdapterArg for AdapterChoice {
        /// A real GPU if there is one, else the software adapter.
        Auto,
        /// A real GPU (discrete, integrated or virtual) only.
        Gpu,
        /// A software (`DeviceType::Cpu`) adapter only, such as Mesa lavapipe.
        Software,
    }
}

value_enum! {
    /// How masks' RLE is written.
    RleArg for RleFormat {
        /// `counts` as a list of numbers (what `pycocotools.mask.frPyObjects` takes).
        Uncompressed,
        /// `counts` as COCO's compressed string (what `pycocotools.mask.decode` and
        /// Detectron2's `bitmask` mask format take).
        Compressed,
    }
}

value_enum! {
    /// How a dataset's samples look.
    AppearanceArg for AppearanceMode {
        /// One white light, Lambert shading, images as drawn (light direction and
        /// intensity, table, background, brick hues and cameras still vary per sample).
        Plain,
        /// Also plastic highlights, coloured key, ambient and fill lights, and per camera
        /// exposure, white balance, shot and read noise, blur, and JPEG re-encoding.
        Randomised,
    }
}
