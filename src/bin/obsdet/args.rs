//! Flags shared by the subcommands, and how they become a camera and
//! method parameters.
use clap::Args;
use obsdet::io::{self, CameraFile, ImageOptions};
use obsdet::{Error, Params, Pinhole, Preset, Result};
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Clone, Default)]
pub struct MethodArgs {
    /// Table I preset: kinect (H_T 0.07 m, H_max 0.20 m, 45°, f 420 px) or
    /// stereo (0.27 m, 0.40 m, 45°, 630 px); lidar (0.15 m, 0.60 m, 45°) for
    /// spinning scanners. Default: kinect, or lidar for a LiDAR input.
    #[arg(long, value_parser = parse_preset)]
    pub preset: Option<Preset>,
    /// Minimum obstacle height H_T in metres (overrides the preset).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub ht: Option<f64>,
    /// Maximum height difference H_max in metres (overrides the preset).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub hmax: Option<f64>,
    /// Minimum slope θ_T in degrees (overrides the preset).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub theta: Option<f64>,
    /// Focal length f of the method in pixels. Default: the preset's when
    /// --preset is given, else the camera's fy, else the kinect preset's.
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub focal: Option<f64>,
}

#[derive(Args, Debug, Clone, Default)]
pub struct CameraArgs {
    /// Camera file: TOML or JSON with fx, fy, cx, cy [, depth_scale,
    /// baseline], a PCL grabber intrinsics XML, or a ROS camera_info.yaml
    /// (image_width, image_height, camera_matrix). Flags below override it.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub fx: Option<f64>,
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub fy: Option<f64>,
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub cx: Option<f64>,
    #[arg(long, value_name = "PX", allow_negative_numbers = true)]
    pub cy: Option<f64>,
    /// Raw depth values per metre: 1000 for millimetres (default), 5000 for TUM.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub depth_scale: Option<f64>,
    /// Metres per raw depth value, as ROS and RealSense say it (0.001 for
    /// millimetres): the inverse of --depth-scale.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub depth_unit: Option<f64>,
    /// Read the 16-bit image as disparity (value / 256 px, KITTI), depth = fx·B/d.
    #[arg(long)]
    pub disparity: bool,
    /// Stereo baseline B in metres, for --disparity.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub baseline: Option<f64>,
    /// The sensor of point inputs (PCD, KITTI .bin): lidar (valid by range,
    /// all around; the full definition only) or camera. Default: lidar for
    /// a .bin, a PCD with a ring field or one whose points surround the
    /// origin; camera otherwise.
    #[arg(long, value_name = "camera|lidar", value_parser = ["camera", "lidar"])]
    pub sensor: Option<String>,
    /// The axes of point inputs: rep103 (x forward, y left, z up; the
    /// default for LiDAR) or optical (x right, y down, z forward).
    #[arg(long, value_name = "rep103|optical", value_parser = ["rep103", "optical"])]
    pub axes: Option<String>,
    /// A folder of camera files named after the frames (STEM.toml, .json or
    /// .xml). Without it or --camera, a depth image uses STEM.toml/.json or
    /// camera.toml/.json beside it.
    #[arg(long, value_name = "DIR")]
    pub cameras: Option<PathBuf>,
}

/// The progress bar of detect and bench: `len` steps on stderr (drawn only
/// on a terminal); `hidden` draws nothing.
pub fn progress(len: usize, hidden: bool) -> indicatif::ProgressBar {
    let bar = if hidden { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(len as u64) };
    bar.with_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} [{elapsed_precise} < {eta}] {msg}")
            .expect("a valid progress template"),
    )
}

fn is_frame(path: &Path) -> bool {
    matches!(io::extension_of(path).as_str(), "pcd" | "bin" | "png" | "tif" | "tiff")
}

/// A file, or the frames (.pcd, .bin, .png, .tif, .tiff) of a directory in name order.
pub fn frames_in(input: &Path) -> Result<Vec<PathBuf>> {
    if input.is_file() {
        return Ok(vec![input.to_path_buf()]);
    }
    if !input.is_dir() {
        return Err(Error::io(input, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file or directory")));
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(input)
        .map_err(|e| Error::io(input, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && is_frame(p))
        .collect();
    frames.sort();
    if frames.is_empty() {
        return Err(Error::format(
            input.display().to_string(),
            "no frames (.pcd, .bin, .png, .tif, .tiff) in this folder",
        ));
    }
    Ok(frames)
}

fn parse_preset(s: &str) -> std::result::Result<Preset, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// What a depth-scale warning says to check.
pub const SCALE_FLAGS: &str =
    "check --depth-scale (raw units per metre: 1000 for millimetres) or --depth-unit (metres per raw unit: 0.001)";

impl CameraArgs {
    /// The depth scale the flags give (raw units per metre): --depth-scale,
    /// or 1 / --depth-unit.
    pub fn scale(&self) -> Result<Option<f64>> {
        match (self.depth_scale, self.depth_unit) {
            (Some(_), Some(_)) => Err(Error::param(
                "depth-unit",
                "--depth-scale and --depth-unit both give the depth unit (one is the other's inverse): give one",
            )),
            (Some(s), None) => io::depth::check_scale(s).map(|_| Some(s)),
            (None, Some(u)) if u.is_finite() && u > 0.0 => Ok(Some(1.0 / u)),
            (None, Some(u)) => Err(Error::param("depth-unit", format!("{u} must be a finite number > 0"))),
            (None, None) => Ok(None),
        }
    }

    /// The camera from the file and flags; `None` when neither names one.
    pub fn camera(&self) -> Result<Option<CameraFile>> {
        let mut camera = match &self.camera {
            Some(path) => Some(CameraFile::read(path)?),
            None => None,
        };
        let flags = [("fx", self.fx), ("fy", self.fy), ("cx", self.cx), ("cy", self.cy)];
        match (&mut camera, flags.iter().all(|(_, v)| v.is_some())) {
            (Some(c), _) => {
                for (slot, v) in
                    [(&mut c.fx, self.fx), (&mut c.fy, self.fy), (&mut c.cx, self.cx), (&mut c.cy, self.cy)]
                {
                    if let Some(v) = v {
                        *slot = v;
                    }
                }
            }
            (None, true) => {
                camera = Some(CameraFile {
                    fx: self.fx.unwrap(),
                    fy: self.fy.unwrap(),
                    cx: self.cx.unwrap(),
                    cy: self.cy.unwrap(),
                    depth_scale: obsdet::io::camera::DEFAULT_DEPTH_SCALE,
                    baseline: None,
                    size: None,
                })
            }
            (None, false) => {
                if let Some((name, _)) =
                    flags.iter().find(|(_, v)| v.is_none()).filter(|_| flags.iter().any(|(_, v)| v.is_some()))
                {
                    return Err(Error::param(
                        "camera",
                        format!("--{name} is missing: give all of --fx --fy --cx --cy, or --camera FILE"),
                    ));
                }
            }
        }
        if let Some(c) = &mut camera {
            if let Some(s) = self.scale()? {
                c.depth_scale = s;
            }
            if self.baseline.is_some() {
                c.baseline = self.baseline;
            }
            c.pinhole()?;
        }
        Ok(camera)
    }

    /// The camera of the frame `path`: --camera/flags, else --cameras DIR,
    /// else a camera file beside the frame (taken only when it parses as
    /// one: a JSON summary beside a frame is not a camera). A PCD holds its
    /// points and looks up no camera.
    pub fn camera_for(&self, path: &Path) -> Result<Option<CameraFile>> {
        Ok(self.camera_file_for(path)?.map(|(_, c)| c))
    }

    /// [`CameraArgs::camera_for`] with the file it came from (None for flags).
    pub fn camera_file_for(&self, path: &Path) -> Result<Option<(Option<PathBuf>, CameraFile)>> {
        if matches!(io::extension_of(path).as_str(), "pcd" | "bin") {
            return Ok(None);
        }
        if let Some(camera) = self.camera()? {
            return Ok(Some((self.camera.clone(), camera)));
        }
        let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        let dir = path.parent().unwrap_or(Path::new("."));
        let found = match &self.cameras {
            Some(cameras) => {
                let candidates = ["toml", "json", "xml"].map(|e| cameras.join(format!("{stem}.{e}")));
                match candidates.into_iter().find(|p| p.is_file()) {
                    Some(p) => Some((CameraFile::read(&p)?, p)),
                    None => None,
                }
            }
            None => [&stem as &str, "camera"]
                .iter()
                .flat_map(|s| ["toml", "json"].map(|e| dir.join(format!("{s}.{e}"))))
                .filter(|p| p.is_file())
                .find_map(|p| CameraFile::read(&p).ok().map(|c| (c, p))),
        };
        let scale = self.scale()?;
        Ok(found.map(|(mut c, p)| {
            if let Some(s) = scale {
                c.depth_scale = s;
            }
            if self.baseline.is_some() {
                c.baseline = self.baseline;
            }
            (Some(p), c)
        }))
    }

    /// `--sensor` and `--axes`.
    pub fn lidar(&self) -> io::lidar::Wanted {
        use io::lidar::{Axes, SensorKind};
        io::lidar::Wanted {
            sensor: self.sensor.as_deref().map(|s| if s == "lidar" { SensorKind::Lidar } else { SensorKind::Camera }),
            axes: self.axes.as_deref().map(|a| if a == "rep103" { Axes::Rep103 } else { Axes::Optical }),
        }
    }

    /// The flags that describe a depth image, given: they mean nothing for
    /// a PCD, which holds its points.
    pub fn image_flags(&self) -> Vec<&'static str> {
        let given = [
            ("--camera", self.camera.is_some()),
            ("--fx", self.fx.is_some()),
            ("--fy", self.fy.is_some()),
            ("--cx", self.cx.is_some()),
            ("--cy", self.cy.is_some()),
            ("--depth-scale", self.depth_scale.is_some()),
            ("--depth-unit", self.depth_unit.is_some()),
            ("--disparity", self.disparity),
            ("--baseline", self.baseline.is_some()),
            ("--cameras", self.cameras.is_some()),
        ];
        given.into_iter().filter(|g| g.1).map(|g| g.0).collect()
    }

    /// Reads the frame `path` with its camera.
    pub fn load(&self, path: &Path) -> Result<io::Frame> {
        io::load(path, &self.options(path)?)
    }

    /// [`CameraArgs::load`], with why the depth scale looks wrong, if it does.
    pub fn load_checked(&self, path: &Path) -> Result<(io::Frame, Option<String>)> {
        io::load_checked(path, &self.options(path)?)
    }

    fn options(&self, path: &Path) -> Result<ImageOptions> {
        Ok(ImageOptions { camera: self.camera_for(path)?, disparity: self.disparity, lidar: self.lidar() })
    }

    /// Refuses image flags when every input is a PCD; warns once when
    /// some are (a sequence may mix both).
    pub fn check_applies(&self, frames: &[PathBuf]) -> Result<()> {
        let flags = self.image_flags();
        let pcds = frames.iter().filter(|f| matches!(io::extension_of(f).as_str(), "pcd" | "bin")).count();
        if flags.is_empty() || pcds == 0 {
            return Ok(());
        }
        let what = format!("{} describe a depth image, but a PCD holds its points", flags.join(", "));
        if pcds == frames.len() {
            return Err(Error::param("camera", format!("{what}: drop them")));
        }
        eprintln!("obsdet: warning: {what}; they apply to the depth images only");
        Ok(())
    }
}

impl MethodArgs {
    /// The method parameters for a frame whose camera is `camera`.
    pub fn params(&self, camera: Option<&Pinhole>) -> Result<Params> {
        self.params_for(camera, false)
    }

    /// [`MethodArgs::params`]; a scanner's frame defaults to the lidar preset.
    pub fn params_for(&self, camera: Option<&Pinhole>, scanner: bool) -> Result<Params> {
        let default = if scanner { Preset::Lidar } else { Preset::Kinect };
        let base = self.preset.unwrap_or(default).params();
        let focal = match (self.focal, self.preset, camera) {
            (Some(f), _, _) => f,
            (None, Some(_), _) | (None, None, None) => base.focal,
            (None, None, Some(c)) => c.fy(),
        };
        Params::new(
            self.ht.unwrap_or(base.ht),
            self.hmax.unwrap_or(base.hmax),
            self.theta.unwrap_or(base.theta_deg),
            focal,
        )
    }
}

/// `--level`: where heights are measured along.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum LevelMode {
    /// Estimate the floor plane and measure heights along its normal.
    Auto,
    /// No rotation: heights along the camera's y axis (the paper's option 1).
    Camera,
}

/// The orientation flags: the frame heights are measured in.
#[derive(Args, Debug, Clone, Default)]
pub struct LevelArgs {
    /// auto: estimate the floor plane (default for backends that take the
    /// level frame); camera: no rotation, the paper's results.
    #[arg(long, value_enum)]
    pub level: Option<LevelMode>,
    /// Gravity's direction in the camera frame (x right, y down, z forward).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_numbers::<3>, allow_hyphen_values = true)]
    pub down: Option<[f64; 3]>,
    /// A fixed mount's nose-down pitch in degrees (with --roll, default 0).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub pitch: Option<f64>,
    /// A fixed mount's roll in degrees, right side lower when positive.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub roll: Option<f64>,
    /// An accelerometer's reading at rest in the camera frame (m/s², any
    /// scale): gravity is its opposite.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_numbers::<3>, allow_hyphen_values = true)]
    pub accel: Option<[f64; 3]>,
    /// A per-frame orientation file (docs/method.md: frame stem or time
    /// stamp, then a down vector or a quaternion); a frame it lacks keeps
    /// the last orientation it gave, else follows --level.
    #[arg(long, value_name = "FILE")]
    pub orientations: Option<PathBuf>,
}

/// `N` comma-separated numbers (`X,Y,Z`, `LO,HI`).
pub fn parse_numbers<const N: usize>(s: &str) -> std::result::Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|f| f.trim().parse::<f64>().map_err(|_| format!("{f:?} is not a number")))
        .collect::<std::result::Result<_, _>>()?;
    let want = ["none", "one", "two", "three"].get(N).copied().unwrap_or("more");
    v.try_into().map_err(|v: Vec<f64>| format!("{} values: give {want}, separated by commas", v.len()))
}

/// The orientation of each frame of a run, from [`LevelArgs`].
pub struct LevelPlan {
    given: Option<obsdet::Down>,
    file: Option<io::orientations::Orientations>,
    /// The last orientation the file gave.
    last: Option<obsdet::Down>,
    fallback: obsdet::Level,
}

impl LevelArgs {
    /// Whether a flag gives the orientation (not the floor estimate).
    pub fn gives_orientation(&self) -> bool {
        self.down.is_some()
            || self.pitch.is_some()
            || self.roll.is_some()
            || self.accel.is_some()
            || self.orientations.is_some()
    }

    /// The plan for `backend`: refuses flags that contradict each other.
    pub fn plan(&self, backend: obsdet::Backend) -> Result<LevelPlan> {
        use obsdet::{Down, Level};
        let sources = [
            ("--down", self.down.is_some()),
            ("--pitch/--roll", self.pitch.is_some() || self.roll.is_some()),
            ("--accel", self.accel.is_some()),
            ("--orientations", self.orientations.is_some()),
        ];
        let named: Vec<&str> = sources.iter().filter(|s| s.1).map(|s| s.0).collect();
        if named.len() > 1 {
            return Err(Error::param("level", format!("{} each give the orientation: give one", named.join(" and "))));
        }
        if let (Some(LevelMode::Camera), Some(flag)) = (self.level, named.first()) {
            return Err(Error::param("level", format!("--level camera means no rotation, but {flag} gives one")));
        }
        let given = if let Some([x, y, z]) = self.down {
            Some(Down::new(x, y, z)?)
        } else if self.pitch.is_some() || self.roll.is_some() {
            Some(Down::from_pitch_roll(self.pitch.unwrap_or(0.0), self.roll.unwrap_or(0.0))?)
        } else if let Some([x, y, z]) = self.accel {
            Some(Down::from_accel(x, y, z)?)
        } else {
            None
        };
        let file = self.orientations.as_deref().map(io::orientations::Orientations::read).transpose()?;
        let fallback = match self.level {
            Some(LevelMode::Camera) => Level::Camera,
            Some(LevelMode::Auto) => Level::Auto,
            None if backend.takes_level() => Level::Auto,
            None => Level::Camera,
        };
        let explicit = given.is_some() || file.is_some() || self.level == Some(LevelMode::Auto);
        if explicit {
            backend.check_takes_level()?;
        }
        Ok(LevelPlan { given, file, last: None, fallback })
    }
}

impl LevelPlan {
    /// The orientation of the frame `path`.
    pub fn for_frame(&mut self, path: &Path) -> obsdet::Level {
        let stem = path.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        self.for_stem(&stem)
    }

    /// An orientation measured for this frame (a bag's IMU): used, and
    /// kept for the frames that have none.
    pub fn remember(&mut self, down: obsdet::Down) -> obsdet::Level {
        self.last = Some(down);
        obsdet::Level::Given(down)
    }

    /// The orientation of the frame named `stem` (a file stem or a stamp).
    pub fn for_stem(&mut self, stem: &str) -> obsdet::Level {
        if let Some(d) = self.given {
            return obsdet::Level::Given(d);
        }
        if let Some(d) = self.last.filter(|_| self.file.is_none()) {
            return obsdet::Level::Given(d); // the previous IMU reading
        }
        if let Some(file) = &self.file {
            if let Some(d) = file.lookup(stem) {
                self.last = Some(d);
            }
            if let Some(d) = self.last {
                return obsdet::Level::Given(d);
            }
        }
        self.fallback
    }
}

/// One line about the orientation a detection used.
pub fn describe_level(level: &obsdet::level::Used) -> String {
    use obsdet::level::Source;
    let what = match level.source {
        Source::Camera => "camera frame".to_string(),
        s => {
            let d = &level.down;
            let mut t = format!(
                "level frame ({}): tilt {:.1}° (pitch {:.1}°, roll {:.1}°)",
                if s == Source::Auto { "floor estimate" } else { "given" },
                d.tilt_deg(),
                d.pitch_deg(),
                d.roll_deg()
            );
            if let Some(p) = &level.plane {
                t += &format!(", camera {:.2} m above the floor ({} points)", p.height_m, p.inliers);
            }
            t
        }
    };
    match &level.note {
        Some(note) => format!("{what}; {note}"),
        None => what,
    }
}

/// A backend named on the command line: clap lists every row of
/// `obsdet::backend::TABLE` with its help, and refuses other names (exit 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BackendArg(pub obsdet::Backend);

const BACKEND_ARGS: [BackendArg; obsdet::Backend::ALL.len()] = {
    let mut out = [BackendArg(obsdet::Backend::Cpu); obsdet::Backend::ALL.len()];
    let mut i = 0;
    while i < obsdet::Backend::ALL.len() {
        out[i] = BackendArg(obsdet::Backend::ALL[i]);
        i += 1;
    }
    out
};

impl clap::ValueEnum for BackendArg {
    fn value_variants<'a>() -> &'a [Self] {
        &BACKEND_ARGS
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let row = self.0.row();
        Some(clap::builder::PossibleValue::new(row.name).help(row.help))
    }
}
