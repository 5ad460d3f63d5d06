//! A run's files in `--out DIR`: `result.json`, `series.csv` (a header naming units),
//! `series.svg` (one panel per series), and ParaView files — `spheres_NNNNNN.vtp` (points with
//! radius, body id and velocity; render with a Glyph filter scaled by radius) and
//! `walls_NNNNNN.vtp` (surfaces) at every [`Every`] (a number of steps, or an interval of
//! simulated time as EDEM's save interval is), collected in `run.pvd`. Every file is written
//! atomically.

use crate::files::write_atomic;
use chufa_core::glam::DVec3;
use chufa_core::{Rig, WallShape, World};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What a checkpoint keeps of the files: the series rows and the frames written so far.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FilesState {
    /// Series rows (time first).
    pub rows: Vec<Vec<f64>>,
    /// Frames: time and the two file names.
    pub frames: Vec<(f64, String, String)>,
}

/// How often a run records a series row or a ParaView frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Every {
    /// Every N steps (0: never). The paper profile takes 18–40x the fast profile's steps, so
    /// the same N gives it as many times the frames.
    Steps(u64),
    /// At the first step of every interval of this many simulated seconds (EDEM's save
    /// interval): the same frames for either profile.
    Seconds(f64),
}

impl Every {
    /// Whether the state after `step`, at `time`, is recorded, given the time of the last record.
    /// Depends on nothing else, so a resumed run records exactly what an uninterrupted one does.
    pub fn due(self, step: u64, time: f64, last: Option<f64>) -> bool {
        match self {
            Every::Steps(0) => false,
            Every::Steps(n) => step % n == 0,
            Every::Seconds(s) => last.is_none_or(|t0| (time / s).floor() > (t0 / s).floor()),
        }
    }
}

/// Collects samples and frames during a run.
pub struct RunFiles {
    dir: PathBuf,
    vtk: Every,
    series: Every,
    columns: Vec<(&'static str, &'static str)>,
    rows: Vec<Vec<f64>>,
    frames: Vec<(f64, String, String)>,
    scratch: Vec<f64>,
}

impl RunFiles {
    /// Files for a run of `rig` in `dir` (created if missing).
    pub fn new<R: Rig + ?Sized>(
        dir: &Path,
        rig: &R,
        vtk: Every,
        series: Every,
    ) -> std::io::Result<Self> {
        crate::files::make_dir(dir).map_err(std::io::Error::other)?;
        let mut columns = vec![("time_s", "s")];
        columns.extend(rig.series().iter().map(|o| (o.key, o.unit)));
        Ok(RunFiles {
            dir: dir.to_path_buf(),
            vtk,
            series: match series {
                Every::Steps(n) => Every::Steps(n.max(1)),
                s => s,
            },
            scratch: vec![0.0; rig.series().len()],
            columns,
            rows: Vec::new(),
            frames: Vec::new(),
        })
    }

    /// Continue collecting from a checkpoint's state.
    pub fn resume(mut self, state: FilesState) -> Self {
        self.rows = state.rows;
        self.frames = state.frames;
        self
    }

    /// The state a checkpoint keeps.
    pub fn state(&self) -> FilesState {
        FilesState {
            rows: self.rows.clone(),
            frames: self.frames.clone(),
        }
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Record the state after a step (and at the start, step 0).
    pub fn observe<R: Rig + ?Sized>(&mut self, world: &World<'_>, rig: &R) -> std::io::Result<()> {
        let (step, time) = (world.step_count(), world.time());
        if self.series.due(step, time, self.rows.last().map(|r| r[0])) {
            rig.sample(world, &mut self.scratch);
            let mut row = vec![time];
            row.extend_from_slice(&self.scratch);
            self.rows.push(row);
        }
        if self.vtk.due(step, time, self.frames.last().map(|f| f.0)) {
            let s = format!("spheres_{step:06}.vtp");
            let w = format!("walls_{step:06}.vtp");
            write_atomic(&self.dir.join(&s), spheres_vtp(world).as_bytes())?;
            write_atomic(&self.dir.join(&w), walls_vtp(world).as_bytes())?;
            self.frames.push((world.time(), s, w));
            self.write_pvd()?;
        }
        Ok(())
    }

    fn write_pvd(&self) -> std::io::Result<()> {
        let mut x = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
        );
        for (t, s, w) in &self.frames {
            let _ = writeln!(x, "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{s}\"/>");
            let _ = writeln!(x, "<DataSet timestep=\"{t:e}\" part=\"1\" file=\"{w}\"/>");
        }
        x.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.dir.join("run.pvd"), x.as_bytes())
    }

    /// Write `result.json`, `series.csv` and `series.svg`.
    pub fn finish(&self, result: &serde_json::Value, title: &str) -> std::io::Result<()> {
        let json = serde_json::to_string_pretty(result).map_err(std::io::Error::other)?;
        write_atomic(&self.dir.join("result.json"), (json + "\n").as_bytes())?;
        let mut csv = self
            .columns
            .iter()
            .map(|(k, _)| *k)
            .collect::<Vec<_>>()
            .join(",");
        csv.push('\n');
        for r in &self.rows {
            csv.push_str(
                &r.iter()
                    .map(|v| format!("{v:e}"))
                    .collect::<Vec<_>>()
                    .join(","),
            );
            csv.push('\n');
        }
        write_atomic(&self.dir.join("series.csv"), csv.as_bytes())?;
        write_atomic(
            &self.dir.join("series.svg"),
            series_svg(title, &self.columns, &self.rows).as_bytes(),
        )?;
        self.write_pvd()
    }
}

fn data_array(
    x: &mut String,
    ty: &str,
    name: &str,
    comps: usize,
    values: impl Iterator<Item = String>,
) {
    let _ = write!(
        x,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    for v in values {
        x.push_str(&v);
        x.push(' ');
    }
    x.push_str("</DataArray>\n");
}

/// The spheres as XML PolyData vertices.
pub fn spheres_vtp(world: &World<'_>) -> String {
    let sp = world.spheres();
    let bodies = world.bodies();
    let n = sp.len();
    let mut x = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<PointData Scalars=\"radius\" Vectors=\"velocity\">\n"
    );
    data_array(
        &mut x,
        "Float64",
        "radius",
        1,
        sp.iter().map(|s| format!("{:e}", s.radius)),
    );
    data_array(
        &mut x,
        "Int32",
        "body",
        1,
        sp.iter().map(|s| s.body.to_string()),
    );
    data_array(
        &mut x,
        "Float64",
        "velocity",
        3,
        sp.iter().map(|s| {
            let b = &bodies[s.body as usize];
            let v = b.velocity + b.angular_velocity.cross(s.position - b.position);
            format!("{:e} {:e} {:e}", v.x, v.y, v.z)
        }),
    );
    x.push_str("</PointData>\n<Points>\n");
    data_array(
        &mut x,
        "Float64",
        "position",
        3,
        sp.iter()
            .map(|s| format!("{:e} {:e} {:e}", s.position.x, s.position.y, s.position.z)),
    );
    x.push_str("</Points>\n<Verts>\n");
    data_array(
        &mut x,
        "Int32",
        "connectivity",
        1,
        (0..n).map(|k| k.to_string()),
    );
    data_array(
        &mut x,
        "Int32",
        "offsets",
        1,
        (1..=n).map(|k| k.to_string()),
    );
    x.push_str("</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    x
}

/// Append four corners; the polygon's point indices.
fn quad_of(points: &mut Vec<DVec3>, corners: [DVec3; 4]) -> Vec<usize> {
    let base = points.len();
    points.extend(corners);
    (base..base + 4).collect()
}

/// The 32 segments of a circle about `axis`: consecutive unit directions in its plane.
fn ring_segments(axis: DVec3) -> impl Iterator<Item = (DVec3, DVec3)> {
    const SEGMENTS: usize = 32;
    let e1 = axis.any_orthonormal_vector();
    let e2 = axis.cross(e1);
    let dir = move |i: usize| {
        let a = std::f64::consts::TAU * i as f64 / SEGMENTS as f64;
        e1 * a.cos() + e2 * a.sin()
    };
    (0..SEGMENTS).map(move |i| (dir(i), dir(i + 1)))
}

/// Wall surfaces as XML PolyData polygons (planes drawn over the grid domain).
pub fn walls_vtp(world: &World<'_>) -> String {
    let cfg = world.config();
    let span = (cfg.domain_max - cfg.domain_min).length();
    let mut points: Vec<DVec3> = Vec::new();
    let mut polys: Vec<Vec<usize>> = Vec::new();
    let mut wall_id: Vec<usize> = Vec::new();
    let quad = |points: &mut Vec<DVec3>, c: DVec3, u: DVec3, v: DVec3| -> Vec<usize> {
        quad_of(points, [c - u - v, c + u - v, c + u + v, c - u + v])
    };
    for (k, w) in world.walls().iter().enumerate() {
        match w.shape {
            WallShape::Plane { point, normal } => {
                let u = normal.any_orthonormal_vector();
                let v = normal.cross(u);
                polys.push(quad(&mut points, point, u * span * 0.5, v * span * 0.5));
                wall_id.push(k);
            }
            WallShape::Rectangle {
                center,
                normal,
                u,
                half_extents,
            } => {
                let v = normal.cross(u);
                polys.push(quad(
                    &mut points,
                    center,
                    u * half_extents[0],
                    v * half_extents[1],
                ));
                wall_id.push(k);
            }
            WallShape::Annulus {
                center,
                normal,
                inner_radius,
                outer_radius,
            } => {
                for (d0, d1) in ring_segments(normal) {
                    polys.push(quad_of(
                        &mut points,
                        [
                            center + d0 * inner_radius,
                            center + d1 * inner_radius,
                            center + d1 * outer_radius,
                            center + d0 * outer_radius,
                        ],
                    ));
                    wall_id.push(k);
                }
            }
            WallShape::Cylinder {
                center,
                axis,
                radius,
                half_length,
            } => {
                let h = axis * half_length;
                for (d0, d1) in ring_segments(axis) {
                    let (r0, r1) = (d0 * radius, d1 * radius);
                    polys.push(quad_of(
                        &mut points,
                        [
                            center + r0 - h,
                            center + r1 - h,
                            center + r1 + h,
                            center + r0 + h,
                        ],
                    ));
                    wall_id.push(k);
                }
            }
        }
    }
    let mut x = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n<CellData Scalars=\"wall\">\n",
        points.len(),
        polys.len()
    );
    data_array(
        &mut x,
        "Int32",
        "wall",
        1,
        wall_id.iter().map(|k| k.to_string()),
    );
    x.push_str("</CellData>\n<Points>\n");
    data_array(
        &mut x,
        "Float64",
        "position",
        3,
        points
            .iter()
            .map(|p| format!("{:e} {:e} {:e}", p.x, p.y, p.z)),
    );
    x.push_str("</Points>\n<Polys>\n");
    data_array(
        &mut x,
        "Int32",
        "connectivity",
        1,
        polys.iter().flatten().map(|k| k.to_string()),
    );
    let mut off = 0;
    data_array(
        &mut x,
        "Int32",
        "offsets",
        1,
        polys.iter().map(|p| {
            off += p.len();
            off.to_string()
        }),
    );
    x.push_str("</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    x
}

/// One panel per series against time, stacked, with its key, unit and range.
pub fn series_svg(title: &str, columns: &[(&str, &str)], rows: &[Vec<f64>]) -> String {
    let panels = columns.len().saturating_sub(1).max(1);
    let (w, ph) = (640.0, 150.0);
    let h = 40.0 + ph * panels as f64;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"10\" y=\"18\" font-size=\"13\">{title}</text>\n"
    );
    let t0 = rows.first().map(|r| r[0]).unwrap_or(0.0);
    let t1 = rows.last().map(|r| r[0]).unwrap_or(1.0).max(t0 + 1e-30);
    for k in 1..columns.len() {
        let top = 30.0 + ph * (k - 1) as f64;
        let (x0, x1, y0, y1) = (70.0, w - 20.0, top + 10.0, top + ph - 30.0);
        let vals: Vec<f64> = rows
            .iter()
            .map(|r| r[k])
            .filter(|v| v.is_finite())
            .collect();
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
        };
        let _ = writeln!(
            s,
            "<rect x=\"{x0}\" y=\"{y0}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#999\"/>",
            x1 - x0,
            y1 - y0
        );
        let _ = writeln!(
            s,
            "<text x=\"{x0}\" y=\"{}\">{} [{}]</text>",
            y0 - 2.0,
            columns[k].0,
            columns[k].1
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{hi:.4}</text>",
            x0 - 4.0,
            y0 + 10.0
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{y1}\" text-anchor=\"end\">{lo:.4}</text>",
            x0 - 4.0
        );
        let _ = writeln!(
            s,
            "<text x=\"{x1}\" y=\"{}\" text-anchor=\"end\">t = {t1:.4} s</text>",
            y1 + 14.0
        );
        let pts: Vec<String> = rows
            .iter()
            .filter(|r| r[k].is_finite())
            .map(|r| {
                let x = x0 + (r[0] - t0) / (t1 - t0) * (x1 - x0);
                let y = y1 - (r[k] - lo) / (hi - lo) * (y1 - y0);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"steelblue\" stroke-width=\"1.2\" points=\"{}\"/>",
            pts.join(" ")
        );
    }
    s.push_str("</svg>\n");
    s
}
