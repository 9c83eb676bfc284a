//! The frame-directory format: a sequence of registered RGB-D frames from one camera, with
//! optional ground truth, as written by the simulator and read by evaluation, replay and
//! outside tools.
//!
//! This page is the specification; tools in other languages can implement it from here.
//!
//! # Layout
//!
//! ```text
//! <dir>/
//!   camera.json          intrinsics shared by every frame
//!   rgb/000000.png       colour image of frame 0
//!   depth/000000.png     depth image of frame 0
//!   gt/000000.json       ground truth of frame 0 (optional)
//!   rgb/000001.png ...
//! ```
//!
//! A frame's index is written in decimal, zero-padded to at least 6 digits (`printf("%06d")`),
//! followed by `.png` or `.json`. Indices need not be contiguous. The frames of a directory are
//! those with a file in `rgb/`; each must have its depth image in `depth/`. Files whose names
//! are not of this form are ignored (writers use them as temporary files).
//!
//! # `camera.json`
//!
//! ```json
//! { "width": 640, "height": 480, "fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5,
//!   "depth_scale_m": 0.001 }
//! ```
//!
//! Pinhole intrinsics in pixels (pixel centres at integer coordinates), the same for the colour
//! and the depth image (they are registered: one pixel grid for both). `depth_scale_m` is metres
//! per unit of the depth image. This is the serde form of [`CameraIntrinsics`].
//!
//! # Images
//!
//! * `rgb/NNNNNN.png`: 8-bit RGB (PNG colour type 2, bit depth 8), `width` × `height`.
//! * `depth/NNNNNN.png`: 16-bit grayscale (PNG colour type 0, bit depth 16), `width` ×
//!   `height`. A value `v` means a depth of `v × depth_scale_m` metres along the optical axis
//!   (z, not the ray length); `0` means no measurement.
//!
//! Readers reject images of another size, colour type or bit depth.
//!
//! # Ground truth: `gt/NNNNNN.json`
//!
//! One JSON object. Everything is in the camera optical frame (REP 103: x right, y down,
//! z forward), lengths in metres:
//!
//! | key                | type          | meaning                                                  |
//! |--------------------|---------------|----------------------------------------------------------|
//! | `floor_normal`     | `[x, y, z]`   | unit normal of the floor plane, pointing up              |
//! | `floor_offset_m`   | number        | `d` such that `n · p + d = 0` for points `p` on the floor |
//! | `drill`            | string        | name of the drill in view                                |
//! | `bbox_xyxy`        | `[x0,y0,x1,y1]` | pixel bounding box of the visible part of the drill    |
//! | `grasp_position_m` | `[x, y, z]`   | grasp point                                              |
//! | `chuck_axis`       | `[x, y, z]`   | unit vector along the drill from body to chuck tip       |
//! | `visible_fraction` | number        | fraction of the drill that is visible, 0..1              |
//!
//! The floor keys are always present. The drill keys are present together or, in a scene
//! without a drill, not at all; of them, `grasp_position_m` and `chuck_axis` may both be left
//! out for a frame labelled with a box only (a recorded frame whose grasp is not known, scored
//! on posed / refused rather than on pose error). For a recorded frame the floor is the plane
//! fitted to table pixels, and the frame's parameters say how it was labelled. Any other top-level key is a parameter of the scenario that
//! produced the frame (e.g. `"distance_m"`, `"yaw_deg"`, `"camera_height_m"`, `"pitch_deg"`),
//! with any JSON value; readers keep them as they are. Files are pretty-printed UTF-8.
//!
//! ```json
//! {
//!   "floor_normal": [0.0, -0.94, -0.34],
//!   "floor_offset_m": 0.8,
//!   "drill": "cordless_a",
//!   "bbox_xyxy": [210.0, 180.5, 402.0, 330.0],
//!   "grasp_position_m": [0.02, 0.11, 0.93],
//!   "chuck_axis": [0.707, 0.0, -0.707],
//!   "visible_fraction": 0.97,
//!   "distance_m": 1.0,
//!   "yaw_deg": 45.0
//! }
//! ```
//!
//! # Use
//!
//! [`FrameDirWriter`] creates a directory and writes frames; [`FrameDir`] opens one and reads
//! them back bit-exactly.
//!
//! ```no_run
//! use graspline_framedir::{CameraIntrinsics, FrameDir, FrameDirWriter, RgbdImage};
//! # fn main() -> Result<(), graspline_framedir::FrameDirError> {
//! let k = CameraIntrinsics::default();
//! let dir = std::path::Path::new("out/run1");
//! let mut writer = FrameDirWriter::create(dir, &k)?;
//! let image = RgbdImage::new(k.width, k.height, vec![0; k.pixel_count() * 3], vec![0; k.pixel_count()])?;
//! writer.write(0, &image, None)?;
//!
//! let frames = FrameDir::open(dir)?;
//! for &index in frames.indices() {
//!     let (image, gt) = frames.read(index)?;
//! }
//! # Ok(())
//! # }
//! ```

mod camera;
mod error;
mod layout;
mod png_io;
mod reader;
mod rgbd;
mod truth;
mod writer;

pub use error::FrameDirError;
pub use reader::FrameDir;
pub use rgbd::RgbdImage;
pub use shared_types::CameraIntrinsics;
pub use truth::{DrillTruth, GraspTruth, GroundTruth};
pub use writer::FrameDirWriter;
