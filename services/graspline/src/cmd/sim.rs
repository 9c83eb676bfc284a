//! `graspline sim`: scenario sets to frame directories, and the preview contact sheet.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use graspline_framedir::{FrameDir, FrameDirWriter, GroundTruth, RgbdImage};
use graspline_sim::drill::{DrillSpec, default_drills_dir, find_mesh_drills};
use graspline_sim::photo::PhotoLibrary;
use graspline_sim::scenario::{self, RandomOptions, RandomScenes};
use graspline_sim::scene::PlacedDrill;
use graspline_sim::{NoiseModel, Posture, Scene, Simulator};
use shared_types::CameraIntrinsics;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ScenarioKind {
    /// The paper's 32 patterns (16 per drill; drills A and B unless --drill is given).
    Paper,
    /// Seeded random scenes: distance, offset, yaw, camera height/pitch/roll, distractors, noise.
    Random,
    /// The random set made harder for detector training: distractors may occlude the drill,
    /// the drill may be cut by the image border, and 10 % of scenes have no drill.
    Train,
    /// Scenes as a robot sees them in a home or workshop: the rich look (textures, highlights,
    /// cast shadows, drills of other colours, colour-camera faults), household clutter that
    /// may touch and partly hide the drill, tables 60 % of the time, cameras 0.3-1.5 m away
    /// looking down 0-80 deg with up to 10 deg of roll, 30 % of drills lying.
    Household,
}

/// Which scenes to render or evaluate; shared by `sim` and `eval`.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    #[arg(long, value_enum, default_value = "paper")]
    pub scenario: ScenarioKind,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of frames (random scenario, default 100; the paper set has a fixed size, which this caps).
    #[arg(long)]
    pub count: Option<usize>,
    /// `a`, `b`, `all` (A, B and every mesh drill) or a path to a mesh drill's drill.toml;
    /// repeat for several. Default: A and B for the paper set, all for the random one.
    #[arg(long = "drill")]
    pub drills: Vec<String>,
    /// Depth noise: ideal, structured-light (Kinect v1) or active-stereo (RealSense D4xx);
    /// default ideal for the paper set, active-stereo for household, structured-light otherwise.
    #[arg(long)]
    pub noise: Option<NoiseModel>,
    /// Where mesh drills are found (default: $GRASPLINE_DRILLS_DIR, else the repository's
    /// data/drills).
    #[arg(long)]
    pub drills_dir: Option<PathBuf>,
    /// Fraction of random/train scenes whose drill lies on its side (default 0 for random,
    /// 0.1 for train).
    #[arg(long)]
    pub lying: Option<f64>,
    /// How far random/train cameras look down, `MIN,MAX` degrees (default 0,35; a robot's
    /// head or arm camera over a table looks down up to 80).
    #[arg(long, value_parser = pitch_range, value_name = "MIN,MAX")]
    pub pitch_deg: Option<(f64, f64)>,
    /// Fraction of random/train/household scenes whose drill stands on a table, the room's
    /// floor below it seen past its edges (default 0; 0.6 for household).
    #[arg(long, value_parser = fraction)]
    pub table: Option<f64>,
    /// Fraction of random/train/household scenes with no drill at all (default 0.1 for
    /// train, else 0).
    #[arg(long, value_parser = fraction)]
    pub drill_free: Option<f64>,
    /// Directory of photographs (PNG/JPEG) to paint on the walls, floors, tables and
    /// packaging of household scenes, for detector training (fetch them with
    /// services/detection/training/fetch_photos.sh). The scenes' geometry is unchanged.
    #[arg(long, value_name = "DIR")]
    pub photos: Option<PathBuf>,
    /// Focal length of the simulated camera in pixels (fx = fy; VGA, principal point at the
    /// centre); default 525 (a Kinect). 1066 is the narrow lens of the YCB-Video camera,
    /// 615 a RealSense D4xx colour camera at 640x480.
    #[arg(long, value_name = "PX")]
    pub focal_px: Option<f64>,
    /// How far random/train/household drills are from the camera, `MIN,MAX` metres
    /// (default 0.4,1.5; household 0.3,1.5).
    #[arg(long, value_parser = distance_range, value_name = "MIN,MAX")]
    pub distance_m: Option<(f64, f64)>,
}

fn distance_range(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("{s:?}: give MIN,MAX with 0.2 <= MIN <= MAX <= 5 metres");
    let (lo, hi) = s.split_once(',').ok_or_else(bad)?;
    let (lo, hi): (f64, f64) = (
        lo.trim().parse().map_err(|_| bad())?,
        hi.trim().parse().map_err(|_| bad())?,
    );
    ((0.2..=5.0).contains(&lo) && (lo..=5.0).contains(&hi))
        .then_some((lo, hi))
        .ok_or_else(bad)
}

fn pitch_range(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("{s:?}: give MIN,MAX with 0 <= MIN <= MAX <= 89 degrees");
    let (lo, hi) = s.split_once(',').ok_or_else(bad)?;
    let (lo, hi): (f64, f64) = (
        lo.trim().parse().map_err(|_| bad())?,
        hi.trim().parse().map_err(|_| bad())?,
    );
    ((0.0..=89.0).contains(&lo) && (lo..=89.0).contains(&hi))
        .then_some((lo, hi))
        .ok_or_else(bad)
}

fn fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: give a fraction in 0..1")),
    }
}

impl ScenarioArgs {
    /// `--pitch-deg`, `--table` and `--drill-free` shape random scenes only: elsewhere they
    /// would be ignored without a word.
    pub fn refuse_random_only(&self, what: &str) -> anyhow::Result<()> {
        if self.pitch_deg.is_some() || self.table.is_some() || self.drill_free.is_some() {
            anyhow::bail!(
                "--pitch-deg, --table and --drill-free apply to --scenario random|train|household, not to {what}"
            );
        }
        if self.photos.is_some() {
            anyhow::bail!("--photos applies to --scenario household, not to {what}");
        }
        if self.focal_px.is_some() || self.distance_m.is_some() {
            anyhow::bail!("--focal-px and --distance-m apply to random-like scenes, not to {what}");
        }
        Ok(())
    }

    /// The simulated camera: the default one, with `--focal-px` when given.
    pub fn intrinsics(&self) -> anyhow::Result<CameraIntrinsics> {
        let mut k = CameraIntrinsics::default();
        if let Some(f) = self.focal_px {
            if !(f.is_finite() && (100.0..=5000.0).contains(&f)) {
                bail!("--focal-px {f}: a focal length in [100, 5000] pixels");
            }
            (k.fx, k.fy) = (f, f);
        }
        Ok(k)
    }

    /// The options of a random-like set (random, train, household).
    pub fn random_options(&self, k: CameraIntrinsics) -> anyhow::Result<RandomOptions> {
        let base = match self.scenario {
            ScenarioKind::Household => RandomOptions::household(),
            _ => RandomOptions::default(),
        };
        let train = self.scenario == ScenarioKind::Train;
        let household = self.scenario == ScenarioKind::Household;
        let photos = match &self.photos {
            None => None,
            Some(_) if !household => bail!("--photos applies to --scenario household only"),
            Some(dir) => Some(
                PhotoLibrary::load_dir(dir)
                    .with_context(|| format!("loading --photos {}", dir.display()))?,
            ),
        };
        Ok(RandomOptions {
            photos,
            pitch_down_deg: self.pitch_deg.unwrap_or(base.pitch_down_deg),
            distance_m: self.distance_m.unwrap_or(base.distance_m),
            table_probability: self.table.unwrap_or(base.table_probability),
            seed: self.seed,
            intrinsics: k,
            drills: self.drill_specs()?,
            mesh_drills_dir: Some(self.drills_dir()),
            noise: self.noise_model(),
            lying_probability: self.lying.unwrap_or(if train {
                0.1
            } else {
                base.lying_probability
            }),
            allow_occlusion: train || household,
            allow_cut_by_border: train,
            empty_probability: self.drill_free.unwrap_or(if train { 0.1 } else { 0.0 }),
            ..base
        })
    }

    /// The depth camera of the set: `--noise`, else the scenario's own.
    pub fn noise_model(&self) -> NoiseModel {
        self.noise.unwrap_or(match self.scenario {
            ScenarioKind::Paper => NoiseModel::Ideal,
            ScenarioKind::Household => RandomOptions::household().noise,
            ScenarioKind::Random | ScenarioKind::Train => RandomOptions::default().noise,
        })
    }

    pub fn drills_dir(&self) -> PathBuf {
        self.drills_dir.clone().unwrap_or_else(default_drills_dir)
    }

    /// The `--drill` values with `all` expanded.
    pub fn drill_specs(&self) -> anyhow::Result<Vec<DrillSpec>> {
        let mut specs = Vec::new();
        for d in &self.drills {
            if d.eq_ignore_ascii_case("all") {
                specs.extend([DrillSpec::A, DrillSpec::B]);
                let dir = self.drills_dir();
                let found = find_mesh_drills(&dir)
                    .with_context(|| format!("looking for mesh drills in {}", dir.display()))?;
                specs.extend(found.into_iter().map(DrillSpec::File));
            } else {
                specs
                    .push(DrillSpec::from_str(d).map_err(|e| anyhow::anyhow!("--drill {d}: {e}"))?);
            }
        }
        Ok(specs)
    }
}

#[derive(Debug, Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub scenes: ScenarioArgs,
    /// Frame directory to write.
    #[arg(long, required_unless_present = "preview")]
    pub out: Option<PathBuf>,
    /// Write a contact sheet of scenes (both procedural drills and every mesh drill) instead.
    #[arg(long, conflicts_with = "out")]
    pub preview: Option<PathBuf>,
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    if let Some(path) = &args.preview {
        return preview(args, path);
    }
    let out = args
        .out
        .as_deref()
        .expect("clap requires --out without --preview");
    let k = args.scenes.intrinsics()?;
    let mut sim = Simulator::new(k);
    let mut writer =
        FrameDirWriter::create(out, &k).with_context(|| format!("creating {}", out.display()))?;
    let scenes = SceneSource::new(&args.scenes, k)?;
    let n = scenes.len();
    for i in 0..n {
        let scene = scenes.get(i)?;
        let frame = sim.render(&scene);
        writer
            .write(i, &frame.image, Some(&frame.truth))
            .with_context(|| format!("writing frame {i}"))?;
    }
    eprintln!("wrote {n} frames to {}", out.display());
    Ok(())
}

/// The scenes a `sim` or `eval` run goes through, in order.
pub enum SceneSource {
    Fixed(Vec<Scene>),
    Random {
        scenes: Box<RandomScenes>,
        count: usize,
    },
}

impl SceneSource {
    pub fn new(args: &ScenarioArgs, k: CameraIntrinsics) -> anyhow::Result<Self> {
        Ok(match args.scenario {
            ScenarioKind::Paper => {
                args.refuse_random_only("the paper set")?;
                let mut v = scenario::paper(&args.drill_specs()?, args.noise_model(), k)?;
                if let Some(c) = args.count {
                    v.truncate(c);
                }
                Self::Fixed(v)
            }
            ScenarioKind::Random | ScenarioKind::Train | ScenarioKind::Household => Self::Random {
                scenes: Box::new(RandomScenes::new(args.random_options(k)?)?),
                count: args.count.unwrap_or(100),
            },
        })
    }

    pub fn len(&self) -> usize {
        match self {
            Self::Fixed(v) => v.len(),
            Self::Random { count, .. } => *count,
        }
    }

    pub fn get(&self, i: usize) -> anyhow::Result<Scene> {
        Ok(match self {
            Self::Fixed(v) => v[i].clone(),
            Self::Random { scenes, .. } => scenes.scene(i)?,
        })
    }
}

/// Per drill: the paper view at 0.6 m and yaw 45, a lying pose, and two random scenes.
fn preview(args: &SimArgs, path: &Path) -> anyhow::Result<()> {
    let dir = args.scenes.drills_dir();
    let mut specs = vec![DrillSpec::A, DrillSpec::B];
    match find_mesh_drills(&dir) {
        Ok(found) if !found.is_empty() => specs.extend(found.into_iter().map(DrillSpec::File)),
        _ => eprintln!(
            "note: no mesh drills under {}; the sheet shows procedural drills only",
            dir.display()
        ),
    }
    let k = CameraIntrinsics::default();
    let mut sim = Simulator::new(k);
    let mut frames = Vec::new();
    for (d, spec) in specs.iter().enumerate() {
        let model = Arc::new(spec.nominal()?);
        let paper = &scenario::paper(std::slice::from_ref(spec), NoiseModel::Ideal, k)?[1];
        frames.push(sim.render(paper));
        let mut lying = Scene::new(
            k,
            graspline_sim::CameraPose {
                height_m: 0.6,
                pitch_down_rad: 30f64.to_radians(),
                roll_rad: 0.0,
            },
        );
        lying.drill = Some(PlacedDrill::on_floor(
            model,
            Posture::Lying,
            [0.05, 0.8],
            120f64.to_radians(),
        ));
        frames.push(sim.render(&lying));
        let random = RandomScenes::new(RandomOptions {
            seed: args.scenes.seed + d as u64,
            drills: vec![spec.clone()],
            ..RandomOptions::default()
        })?;
        for i in 0..2 {
            frames.push(sim.render(&random.scene(i)?));
        }
    }
    let sheet = graspline_sim::preview::contact_sheet(&frames, 4, 4);
    if sheet.width == 0 {
        bail!("nothing to preview");
    }
    image::save_buffer(
        path,
        &sheet.rgb,
        sheet.width,
        sheet.height,
        image::ExtendedColorType::Rgb8,
    )
    .with_context(|| format!("writing {}", path.display()))?;
    eprintln!(
        "wrote a {}x{} preview of {} scenes to {}",
        sheet.width,
        sheet.height,
        frames.len(),
        path.display()
    );
    Ok(())
}

/// A frame directory read for scoring: every frame must carry its ground truth.
pub struct LabelledFrames {
    frames: FrameDir,
    /// The command that needs the ground truth, for the error message.
    command: &'static str,
}

impl LabelledFrames {
    pub fn open(dir: &Path, command: &'static str) -> anyhow::Result<Self> {
        let frames = FrameDir::open(dir)
            .with_context(|| format!("opening frame directory {}", dir.display()))?;
        Ok(Self { frames, command })
    }

    pub fn intrinsics(&self) -> CameraIntrinsics {
        *self.frames.intrinsics()
    }

    pub fn indices(&self) -> &[usize] {
        self.frames.indices()
    }

    pub fn read(&self, i: usize) -> anyhow::Result<(RgbdImage, GroundTruth)> {
        let (image, truth) = self
            .frames
            .read(i)
            .with_context(|| format!("reading frame {i}"))?;
        let Some(truth) = truth else {
            bail!(
                "frame {i} of {} has no gt/ file: {} needs ground truth",
                self.frames.dir().display(),
                self.command
            );
        };
        Ok((image, truth))
    }
}
