//! The synthetic RGB-D depth camera that stands in for a real driver in demos, tests and
//! benchmarks.
//!
//! A [`scene::Scene`] (floor, optional walls, distractors, one drill) is rendered by the
//! [`render::Renderer`] through a pinhole camera into RGB8 and 16-bit depth, with the
//! ground truth of the drill's grasp in the camera optical frame (REP 103: x right, y down,
//! z forward). [`noise`] turns ideal depth into Kinect-like depth and [`scenario`] builds the
//! paper's 32 patterns and seeded random sets.
//!
//! Two looks. The plain look (flat colours, checkers, matte Lambert, no shadows) is what
//! every set rendered before the household set and still renders bit for bit. The rich look
//! ([`scene::RichLook`], drawn per scene by [`household::random_look`]) adds solid textures
//! ([`surface`]: wood, fabric, mottled paint, printed labels), a Blinn-Phong highlight, cast
//! shadows from a shadow map ([`shadow`]), drills repainted green, blue, yellow, black..., and
//! what a colour camera does ([`colour_camera`]: exposure, white balance, tone curve,
//! vignetting, blur, sensor noise, JPEG). The household set
//! ([`scenario::RandomOptions::household`]) uses it with clutter from a home or workshop that
//! may touch the drill ([`household::clutter`]).
//!
//! World frame used by scenes: metres, Z up, the floor is z = 0.

pub mod camera;
pub mod colour_camera;
pub mod drill;
pub mod household;
pub mod mesh;
pub mod noise;
pub mod photo;
pub mod primitives;
pub mod render;
pub mod scenario;
pub mod scene;
pub mod shadow;
pub mod surface;

pub use camera::CameraPose;
pub use noise::NoiseModel;
pub use scene::{Posture, Scene, SimFrame, Simulator, Table};
pub mod preview;
