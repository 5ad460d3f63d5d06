//! `chufa varieties`, `chufa shape` and `chufa population`: seed data, shapes and populations as a
//! user sees them (text, JSON, SVG).

use chufa_core::{Clump, ShapeBuilder, SphereDef};
use chufa_seeds::shape::{Fidelity, Filling, fidelity, greedy_spheres, make_clump};
use chufa_seeds::{
    BUILTIN, Generator, MassMode, MassModel, Population, SeedShape, SeedSize, Surface, Variety,
    summarize,
};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use serde_json::{Value, json};

/// Which builder makes the spheres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builder {
    /// The paper's filling method (its sphere counts only).
    Paper,
    /// Greedy filling, 1..=16 spheres.
    Greedy,
}

/// The mean seed of a variety.
pub fn mean_size(v: &dyn Variety) -> SeedSize {
    let d = v.dimensions();
    SeedSize {
        length_mm: d.length.mean_mm,
        width_mm: d.width.mean_mm,
        thickness_mm: d.thickness.mean_mm,
    }
}

/// Every variety with its data, as JSON.
pub fn varieties_json() -> Value {
    Value::Array(BUILTIN.iter().map(|v| variety_json(*v)).collect())
}

fn variety_json(v: &dyn Variety) -> Value {
    let d = v.dimensions();
    let stat = |s: chufa_seeds::variety::SizeStat| json!({"mean_mm": s.mean_mm, "sd_mm": s.sd_mm});
    let c = v.calibrated();
    let surfaces: serde_json::Map<String, Value> = Surface::ALL
        .iter()
        .map(|s| {
            (s.key().to_string(), json!({"restitution": v.surface_restitution(*s), "static_friction": v.surface_friction(*s)}))
        })
        .collect();
    json!({
        "key": v.key(),
        "name": v.name(),
        "density_kg_m3": v.density_kg_m3(),
        "moisture_pct": v.moisture_pct(),
        "thousand_seed_weight_g": v.thousand_seed_weight_g(),
        "length": stat(d.length), "width": stat(d.width), "thickness": stat(d.thickness),
        "youngs_modulus_pa": v.youngs_modulus_pa(),
        "poisson_ratio": v.poisson_ratio(),
        "shear_modulus_pa": v.shear_modulus_pa(),
        "seed_restitution": v.seed_restitution(),
        "surfaces": surfaces,
        "calibrated": {"shear_modulus_pa": c.shear_modulus_pa, "poisson_ratio": c.poisson_ratio,
            "restitution": c.restitution, "static_friction": c.static_friction, "rolling_friction": c.rolling_friction},
        "paper_sphere_counts": v.paper_sphere_counts(),
        "source": v.source(),
    })
}

/// Print the varieties as a table.
pub fn print_varieties() {
    crate::outln!(
        "{:<9} {:<9} {:>8} {:>7} {:>7}  {:<22} {:<22} {:<22} {:>8} {:>6}",
        "key",
        "name",
        "density",
        "moist.",
        "TSW",
        "length mm",
        "width mm",
        "thickness mm",
        "E MPa",
        "spheres"
    );
    for v in BUILTIN {
        let d = v.dimensions();
        let f = |s: chufa_seeds::variety::SizeStat| format!("{:.2} ± {:.2}", s.mean_mm, s.sd_mm);
        crate::outln!(
            "{:<9} {:<9} {:>8.0} {:>6.1}% {:>6.0}g  {:<22} {:<22} {:<22} {:>8.1} {:>6}",
            v.key(),
            v.name(),
            v.density_kg_m3(),
            v.moisture_pct(),
            v.thousand_seed_weight_g(),
            f(d.length),
            f(d.width),
            f(d.thickness),
            v.youngs_modulus_pa() / 1e6,
            v.paper_sphere_counts()
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join("/")
        );
    }
    crate::outln!(
        "restitution (seed, pmma, steel, copper) and static friction (pmma, steel, copper):"
    );
    for v in BUILTIN {
        crate::outln!(
            "  {:<9} e = {:.2}, {:.2}, {:.2}, {:.2}   μs = {:.2}, {:.2}, {:.2}   calibrated seed–seed μs = {:.2}",
            v.key(),
            v.seed_restitution(),
            v.surface_restitution(Surface::Pmma),
            v.surface_restitution(Surface::Steel),
            v.surface_restitution(Surface::Copper),
            v.surface_friction(Surface::Pmma),
            v.surface_friction(Surface::Steel),
            v.surface_friction(Surface::Copper),
            v.calibrated().static_friction
        );
    }
}

/// A built shape with its metrics.
pub struct ShapeReport {
    /// Seed shape (ellipsoid and hilum).
    pub shape: SeedShape,
    /// Spheres in the seed frame (as built, before any principal-frame move).
    pub seed_frame: Vec<SphereDef>,
    /// The clump (principal frame for union mass).
    pub clump: Clump,
    /// Fidelity.
    pub fidelity: Fidelity,
}

/// Build the mean seed of `v` with `n` spheres.
pub fn build_shape(
    v: &'static dyn Variety,
    n: usize,
    builder: Builder,
    mass: MassMode,
) -> Result<ShapeReport, String> {
    let shape = SeedShape::new(v, &mean_size(v)).map_err(|e| e.to_string())?;
    let spheres = match builder {
        Builder::Paper => {
            let plan = Filling::for_variety(v.key()).ok_or_else(|| {
                format!(
                    "variety {} has no paper filling plan (use --builder greedy)",
                    v.key()
                )
            })?;
            let b = chufa_seeds::PaperFilling { plan };
            if !b.sphere_counts().contains(&n) {
                return Err(format!(
                    "spheres = {n} is not a count of the paper's models for {} (valid: {})",
                    v.name(),
                    plan.counts
                        .iter()
                        .map(|c| c.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            plan.spheres(&shape, n, chufa_contact::materials::SEED)
                .map_err(|e| e.to_string())?
        }
        Builder::Greedy => greedy_spheres(&shape, n, chufa_contact::materials::SEED)
            .map_err(|_| format!("spheres = {n} is outside 1..=16 for the greedy builder"))?,
    };
    let clump = make_clump(&shape, &spheres, v.density_kg_m3(), mass).map_err(|e| e.to_string())?;
    let fidelity = fidelity(&shape, &spheres);
    Ok(ShapeReport {
        shape,
        seed_frame: spheres.to_vec(),
        clump,
        fidelity,
    })
}

/// The JSON of `chufa shape --json`.
pub fn shape_json(v: &dyn Variety, r: &ShapeReport, builder: Builder, mass: MassMode) -> Value {
    let spheres: Vec<Value> = r
        .clump
        .spheres
        .iter()
        .map(|s| json!({"x_mm": s.offset.x * 1e3, "y_mm": s.offset.y * 1e3, "z_mm": s.offset.z * 1e3, "radius_mm": s.radius * 1e3}))
        .collect();
    let volume = r.clump.mass / v.density_kg_m3();
    let h = r.shape.ellipsoid.half * 1e3;
    json!({
        "variety": v.key(),
        "builder": match builder { Builder::Paper => "paper", Builder::Greedy => "greedy" },
        "mass_mode": match mass { MassMode::Ellipsoid => "ellipsoid", MassMode::Union => "union" },
        "spheres": spheres,
        "volume_mm3": volume * 1e9,
        "mass_g": r.clump.mass * 1e3,
        "principal_inertia_kg_m2": [r.clump.inertia.x, r.clump.inertia.y, r.clump.inertia.z],
        "iou": r.fidelity.iou,
        "union_volume_mm3": r.fidelity.union_volume_m3 * 1e9,
        "ellipsoid_volume_mm3": r.fidelity.ellipsoid_volume_m3 * 1e9,
        "max_surface_deviation_mm": r.fidelity.max_surface_deviation_m * 1e3,
        "ellipsoid_half_axes_mm": [h.x, h.y, h.z],
        "hilum": {"x_mm": r.shape.hilum_center.x * 1e3, "radius_mm": r.shape.hilum_radius * 1e3},
    })
}

/// Three orthographic views (top x–y, front x–z, side y–z) of the spheres in the seed frame with
/// the ellipsoid outline and the hilum dashed, as the paper's Figure 14.
pub fn shape_svg(v: &dyn Variety, r: &ShapeReport) -> String {
    let h = r.shape.ellipsoid.half * 1e3;
    let ext = h.max_element() * 1.25;
    let scale = 90.0 / ext; // px per mm, each view 200 px wide
    let views: [(&str, usize, usize); 3] = [
        ("top (x–y)", 0, 1),
        ("front (x–z)", 0, 2),
        ("side (y–z)", 1, 2),
    ];
    let mut s = String::new();
    s.push_str(&format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"660\" height=\"250\" viewBox=\"0 0 660 250\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"660\" height=\"250\" fill=\"white\"/>\n<text x=\"10\" y=\"18\">{} — {} spheres, IoU {:.3}, max surface deviation {:.2} mm</text>\n",
        v.name(), r.seed_frame.len(), r.fidelity.iou, r.fidelity.max_surface_deviation_m * 1e3
    ));
    for (k, (title, a, b)) in views.iter().enumerate() {
        let cx = 110.0 + 220.0 * k as f64;
        let cy = 135.0;
        s.push_str(&format!(
            "<text x=\"{:.0}\" y=\"240\" text-anchor=\"middle\">{title}</text>\n",
            cx
        ));
        s.push_str(&format!(
            "<ellipse cx=\"{cx:.1}\" cy=\"{cy:.1}\" rx=\"{:.2}\" ry=\"{:.2}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"/>\n",
            h[*a] * scale, h[*b] * scale
        ));
        for (i, sp) in r.seed_frame.iter().enumerate() {
            let p = sp.offset * 1e3;
            let hilum =
                i + 1 == r.seed_frame.len() && (sp.offset - r.shape.hilum_center).length() < 1e-12;
            s.push_str(&format!(
                "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"{:.2}\" fill=\"{}\" fill-opacity=\"0.35\" stroke=\"{}\"{}/>\n",
                cx + p[*a] * scale,
                cy - p[*b] * scale,
                sp.radius * 1e3 * scale,
                if hilum { "orange" } else { "steelblue" },
                if hilum { "darkorange" } else { "navy" },
                if hilum { " stroke-dasharray=\"3,2\"" } else { "" }
            ));
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Print a shape report as text.
pub fn print_shape(v: &dyn Variety, r: &ShapeReport) {
    crate::outln!(
        "{}: {} spheres (mm, body frame: principal axes, centre of mass at the origin)",
        v.name(),
        r.clump.spheres.len()
    );
    crate::outln!(
        "  {:>3} {:>8} {:>8} {:>8} {:>8}",
        "#",
        "x",
        "y",
        "z",
        "radius"
    );
    for (i, s) in r.clump.spheres.iter().enumerate() {
        let p = s.offset * 1e3;
        crate::outln!(
            "  {:>3} {:>8.3} {:>8.3} {:>8.3} {:>8.3}",
            i + 1,
            p.x,
            p.y,
            p.z,
            s.radius * 1e3
        );
    }
    let f = &r.fidelity;
    crate::outln!(
        "  mass {:.4} g, volume {:.1} mm³, principal inertia {:.4e} {:.4e} {:.4e} kg m²",
        r.clump.mass * 1e3,
        r.clump.mass / v.density_kg_m3() * 1e9,
        r.clump.inertia.x,
        r.clump.inertia.y,
        r.clump.inertia.z
    );
    crate::outln!(
        "  fidelity: union {:.1} mm³ of the ellipsoid's {:.1} mm³, IoU {:.3}, max surface deviation {:.3} mm",
        f.union_volume_m3 * 1e9,
        f.ellipsoid_volume_m3 * 1e9,
        f.iou,
        f.max_surface_deviation_m * 1e3
    );
}

/// Draw a population and report it as JSON.
pub fn population_json(
    v: &dyn Variety,
    generator: Generator,
    mass: MassModel,
    count: u64,
    seed: u64,
) -> Result<Value, String> {
    let pop = Population::new(v, generator).map_err(|e| e.to_string())?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let s = summarize(v, &pop, mass, count, &mut rng);
    let d = v.dimensions();
    let triple = |s: &SeedSize| json!({"length": s.length_mm, "width": s.width_mm, "thickness": s.thickness_mm});
    Ok(json!({
        "variety": v.key(),
        "generator": generator.key(),
        "mass_model": match mass { MassModel::Ellipsoid => "ellipsoid", MassModel::MatchMeasured => "matched" },
        "count": s.count,
        "seed": seed,
        "mean_mm": triple(&s.mean),
        "sd_mm": triple(&s.sd),
        "thousand_seed_weight_g": s.thousand_seed_weight_g,
        "rejected": s.rejected,
        "measured": {
            "mean_mm": {"length": d.length.mean_mm, "width": d.width.mean_mm, "thickness": d.thickness.mean_mm},
            "sd_mm": {"length": d.length.sd_mm, "width": d.width.sd_mm, "thickness": d.thickness.sd_mm},
            "thousand_seed_weight_g": v.thousand_seed_weight_g(),
        },
    }))
}

/// Print a population report.
pub fn print_population(v: &dyn Variety, j: &Value) {
    let g = |a: &str, b: &str| j[a][b].as_f64().unwrap_or(f64::NAN);
    let m = |a: &str, b: &str| j["measured"][a][b].as_f64().unwrap_or(f64::NAN);
    crate::outln!(
        "{}: {} seeds, generator {}, seed {}",
        v.name(),
        j["count"],
        j["generator"].as_str().unwrap_or(""),
        j["seed"]
    );
    crate::outln!("  {:<10} {:>16} {:>16}", "", "drawn mm", "measured mm");
    for k in ["length", "width", "thickness"] {
        crate::outln!(
            "  {:<10} {:>7.3} ± {:<6.3} {:>7.3} ± {:<6.3}",
            k,
            g("mean_mm", k),
            g("sd_mm", k),
            m("mean_mm", k),
            m("sd_mm", k)
        );
    }
    crate::outln!(
        "  thousand-seed weight {:.1} g (measured {:.0} g, mass model {})",
        j["thousand_seed_weight_g"].as_f64().unwrap_or(f64::NAN),
        v.thousand_seed_weight_g(),
        j["mass_model"].as_str().unwrap_or("")
    );
    crate::outln!("  rejected draws: {}", j["rejected"]);
}
