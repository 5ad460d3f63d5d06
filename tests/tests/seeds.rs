//! Seeds: varieties, populations, shape builders and mass properties against Tables 1–3, 12 and
//! hand calculations.

use chufa_core::ShapeBuilder;
use chufa_core::glam::DVec3;
use chufa_core::{Interaction, SphereDef};
use chufa_seeds::population::Generator;
use chufa_seeds::shape::{
    Ellipsoid, Filling, fidelity, greedy_spheres, make_clump, union_mass_properties,
};
use chufa_seeds::variety::{Axes, Calibrated, Dim, Dimensions, SizeStat, Surface};
use chufa_seeds::{
    BUILTIN, GreedyFilling, MassMode, MassModel, PaperFilling, ParameterSet, Population,
    SeedDescription, SeedShape, SeedSize, Variety, material_table, summarize,
};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn mean_size(v: &dyn Variety) -> SeedSize {
    let d = v.dimensions();
    SeedSize {
        length_mm: d.length.mean_mm,
        width_mm: d.width.mean_mm,
        thickness_mm: d.thickness.mean_mm,
    }
}

#[test]
fn measured_generator_reproduces_table_2() {
    // 10,000 draws: the standard error of a mean is sd/100 (< 0.2 % of it here) and of an sd about
    // 0.7 %; the 3 % and 15 % bounds leave room for the rejection floor (never hit here).
    for v in BUILTIN {
        let pop = Population::new(v, Generator::Measured).unwrap();
        let s = summarize(v, &pop, MassModel::Ellipsoid, 10_000, &mut rng(1));
        let d = v.dimensions();
        for (got_m, got_s, want) in [
            (s.mean.length_mm, s.sd.length_mm, d.length),
            (s.mean.width_mm, s.sd.width_mm, d.width),
            (s.mean.thickness_mm, s.sd.thickness_mm, d.thickness),
        ] {
            assert!(
                (got_m - want.mean_mm).abs() < 0.03 * want.mean_mm,
                "{}: mean {got_m} vs {want:?}",
                v.key()
            );
            assert!(
                (got_s - want.sd_mm).abs() < 0.15 * want.sd_mm,
                "{}: sd {got_s} vs {want:?}",
                v.key()
            );
        }
        assert_eq!(s.rejected, 0);
    }
}

#[test]
fn thousand_seed_weight_beside_table_1() {
    // Ellipsoid of the measured dimensions at the measured density: Jinong 2 and 3 within 5 % of
    // Table 1. Jinong 1's own data disagree: 1.34 g/cm³ × π/6 × 9.63 × 9.11 × 7.94 mm³ = 0.489 g, 14 %
    // above 427 g per thousand. The mass-matching model (a stated shape factor) brings all within 5 %.
    // Sampling error of a 10,000-seed mean mass: about 0.4 %.
    for v in BUILTIN {
        let pop = Population::new(v, Generator::Measured).unwrap();
        let plain =
            summarize(v, &pop, MassModel::Ellipsoid, 10_000, &mut rng(2)).thousand_seed_weight_g;
        let matched = summarize(v, &pop, MassModel::MatchMeasured, 10_000, &mut rng(2))
            .thousand_seed_weight_g;
        let tsw = v.thousand_seed_weight_g();
        let miss = (plain - tsw) / tsw;
        if v.key() == "jinong1" {
            assert!(
                miss > 0.10 && miss < 0.18,
                "Jinong 1 ellipsoid TSW {plain} g, {:.1} %",
                100.0 * miss
            );
        } else {
            assert!(miss.abs() < 0.05, "{}: TSW {plain} g vs {tsw} g", v.key());
        }
        assert!(
            (matched - tsw).abs() < 0.05 * tsw,
            "{}: matched TSW {matched} g vs {tsw} g",
            v.key()
        );
    }
    let f = MassModel::MatchMeasured.shape_factor(&chufa_seeds::Jinong1);
    assert!((f - 0.874).abs() < 0.001, "Jinong 1 shape factor {f}");
}

#[test]
fn relations_generator_rejects_and_misses_table_2() {
    // Table 3 peaks at 1.5 w0 and is negative below w0: draws below 10 % of a mean are rejected and
    // counted, none is ever non-positive. And the relations miss Table 2: measured with 10,000
    // draws, Jinong 1's length comes out 9.79 ± 0.97 mm against 9.63 ± 0.54 (1.8x the sd: the
    // relation folds the wide width spread onto the length), Jinong 2's thickness 5.12 mm against
    // 5.80 (−12 %). The bounds below bracket those figures, far outside sampling noise (< 1 %).
    for v in BUILTIN {
        let pop = Population::new(v, Generator::Relations).unwrap();
        let mut r = rng(3);
        let mut rejected = 0;
        for _ in 0..10_000 {
            let (s, k) = pop.sample(&mut r);
            rejected += k;
            assert!(s.length_mm > 0.0 && s.width_mm > 0.0 && s.thickness_mm > 0.0);
        }
        assert!(rejected > 0, "{}: some widths fall below w0", v.key());
    }
    let v = &chufa_seeds::Jinong1;
    let pop = Population::new(v, Generator::Relations).unwrap();
    let s = summarize(v, &pop, MassModel::Ellipsoid, 10_000, &mut rng(4));
    let ratio = s.sd.length_mm / v.dimensions().length.sd_mm;
    assert!(
        ratio > 1.5 && ratio < 2.2,
        "Jinong 1 relation length sd / measured sd = {ratio}"
    );
    let v2 = &chufa_seeds::Jinong2;
    let pop2 = Population::new(v2, Generator::Relations).unwrap();
    let s2 = summarize(v2, &pop2, MassModel::Ellipsoid, 10_000, &mut rng(4));
    let miss = s2.mean.thickness_mm / v2.dimensions().thickness.mean_mm - 1.0;
    assert!(
        miss < -0.08 && miss > -0.16,
        "Jinong 2 relation thickness mean miss {miss}"
    );
}

#[test]
fn volume_generator_scales_one_template() {
    let v = &chufa_seeds::Jinong3;
    let pop = Population::new(v, Generator::Volume).unwrap();
    let mut r = rng(5);
    let m = mean_size(v);
    for _ in 0..1000 {
        let (s, _) = pop.sample(&mut r);
        // One shape, scaled: the aspect ratios are the template's to rounding.
        assert!((s.length_mm / s.width_mm - m.length_mm / m.width_mm).abs() < 1e-12);
        assert!(s.thickness_mm > 0.0);
    }
}

#[test]
fn inscribed_radius_hand_calculations() {
    // Sphere: r − |p|. Prolate spheroid a = 2, b = c = 1 on its axis at x = 1: the normal from the
    // surface meets the axis there at distance b sqrt(1 − x²/(a² − b²)) = sqrt(2/3). Tolerance
    // 1e-6: a point on an axis is nudged by 1e-7 of the half axis (see inscribed_radius).
    let s = Ellipsoid {
        half: DVec3::splat(1.0),
    };
    assert!((s.inscribed_radius(DVec3::new(0.3, 0.2, 0.1)) - (1.0 - 0.14f64.sqrt())).abs() < 1e-9);
    let e = Ellipsoid {
        half: DVec3::new(2.0, 1.0, 1.0),
    };
    assert!((e.inscribed_radius(DVec3::new(1.0, 0.0, 0.0)) - (2.0f64 / 3.0).sqrt()).abs() < 1e-6);
    assert!((e.inscribed_radius(DVec3::ZERO) - 1.0).abs() < 1e-6);
    let t = Ellipsoid {
        half: DVec3::new(3.0, 1.0, 2.0),
    };
    assert!((t.inscribed_radius(DVec3::ZERO) - 1.0).abs() < 1e-6);
}

#[test]
fn analytic_mass_properties_and_the_table_12_error() {
    // Jinong 1 at its mean size, half axes a = 4.815, b = 3.97 (T/2), c = 4.555 mm (W/2):
    // V = 4/3 π a b c = 364.73 mm³, m = 0.48874 g, I_x = m (b² + c²)/5 = 3.5690e-9 kg m².
    // Table 12 gives V = 2.91722e-6 m³: the volume with full axes, 8x the correct one.
    let v = &chufa_seeds::Jinong1;
    let shape = SeedShape::new(v, &mean_size(v)).unwrap();
    let c = make_clump(
        &shape,
        &[SphereDef {
            offset: DVec3::ZERO,
            radius: 1e-3,
            material: 0,
        }],
        v.density_kg_m3(),
        MassMode::Ellipsoid,
    )
    .unwrap();
    let vol = shape.ellipsoid.volume();
    assert!((vol - 3.6473e-7).abs() < 1e-10, "{vol}");
    assert!((c.mass - 4.8874e-4).abs() < 1e-7, "{}", c.mass);
    assert!((c.inertia.x - 3.5690e-9).abs() < 2e-12, "{}", c.inertia.x);
    assert!(
        (2.91722e-6 / vol - 8.0).abs() < 0.01,
        "Table 12 / correct = {}",
        2.91722e-6 / vol
    );
}

#[test]
fn union_integration_against_a_sphere_and_an_ellipsoid_free_union() {
    // 2^18 quasi-random points: volume within 0.2 %, inertia within 0.5 % of 2/5 m r².
    let s = [SphereDef {
        offset: DVec3::new(1e-3, 0.0, 0.0),
        radius: 4e-3,
        material: 0,
    }];
    let (v, com, i) = union_mass_properties(&s, 1000.0);
    let exact = 4.0 / 3.0 * std::f64::consts::PI * 64e-9;
    assert!((v - exact).abs() < 0.002 * exact, "{v} vs {exact}");
    assert!((com - s[0].offset).length() < 1e-5);
    let m = 1000.0 * exact;
    assert!((i.x_axis.x - 0.4 * m * 16e-6).abs() < 0.005 * 0.4 * m * 16e-6);
}

#[test]
fn fidelity_improves_with_sphere_count_for_every_variety() {
    for v in BUILTIN {
        let shape = SeedShape::new(v, &mean_size(v)).unwrap();
        let plan = Filling::for_variety(v.key()).unwrap();
        // The runner checks `--spheres` against the variety's list before a run and builds from
        // the plan's: the two tables must name the same models.
        assert_eq!(plan.counts, v.paper_sphere_counts(), "{}", v.key());
        let mut last = 0.0;
        for &n in plan.counts {
            let sp = plan.spheres(&shape, n, 0).unwrap();
            assert_eq!(sp.len(), n);
            let f = fidelity(&shape, &sp);
            assert!(
                f.iou > last,
                "{} {n} spheres: IoU {} after {last}",
                v.key(),
                f.iou
            );
            assert!(f.union_volume_m3 <= 1.02 * f.ellipsoid_volume_m3 + 1e-12);
            last = f.iou;
        }
        let mut last = 0.0;
        for n in [1, 4, 8, 12, 16] {
            let f = fidelity(&shape, &greedy_spheres(&shape, n, 0).unwrap());
            assert!(
                f.iou > last,
                "{} greedy {n}: IoU {} after {last}",
                v.key(),
                f.iou
            );
            last = f.iou;
        }
    }
}

#[test]
fn paper_builder_rejects_other_counts_and_builds_principal_clumps() {
    let v: &'static dyn Variety = &chufa_seeds::Jinong2;
    let b = PaperFilling {
        plan: Filling::JINONG2,
    };
    let d = SeedDescription {
        variety: v,
        size: mean_size(v),
        mass: MassMode::Union,
    };
    assert!(b.build(&d, 7, v.density_kg_m3(), 0).is_err());
    let c = b.build(&d, 9, v.density_kg_m3(), 0).unwrap();
    assert_eq!(c.spheres.len(), 9);
    assert!(c.inertia.x <= c.inertia.y && c.inertia.y <= c.inertia.z);
    // The union is inside the ellipsoid (plus the small hilum): lighter than the full ellipsoid.
    let full = v.density_kg_m3() * SeedShape::new(v, &mean_size(v)).unwrap().ellipsoid.volume();
    assert!(c.mass < full && c.mass > 0.5 * full, "{} vs {full}", c.mass);
}

/// A researcher's own crop, added without touching chufa: soybean (round, no width relations).
struct Soybean;

impl Variety for Soybean {
    fn key(&self) -> &'static str {
        "soybean"
    }
    fn name(&self) -> &'static str {
        "Soybean (example)"
    }
    fn source(&self) -> &'static str {
        "illustrative values"
    }
    fn density_kg_m3(&self) -> f64 {
        1200.0
    }
    fn moisture_pct(&self) -> f64 {
        12.0
    }
    fn thousand_seed_weight_g(&self) -> f64 {
        180.0
    }
    fn dimensions(&self) -> Dimensions {
        Dimensions {
            length: SizeStat {
                mean_mm: 7.6,
                sd_mm: 0.4,
            },
            width: SizeStat {
                mean_mm: 6.9,
                sd_mm: 0.4,
            },
            thickness: SizeStat {
                mean_mm: 5.8,
                sd_mm: 0.4,
            },
        }
    }
    fn youngs_modulus_pa(&self) -> f64 {
        1.2e8
    }
    fn seed_restitution(&self) -> f64 {
        0.5
    }
    fn surface_restitution(&self, _: Surface) -> f64 {
        0.6
    }
    fn surface_friction(&self, _: Surface) -> f64 {
        0.3
    }
    fn calibrated(&self) -> Calibrated {
        Calibrated {
            shear_modulus_pa: 4e7,
            poisson_ratio: 0.3,
            restitution: 0.5,
            static_friction: 0.4,
            rolling_friction: 0.02,
            pmma: Interaction::new(0.6, 0.3, 0.02).unwrap(),
        }
    }
    fn paper_sphere_counts(&self) -> &'static [usize] {
        &[]
    }
    fn axes(&self) -> Axes {
        Axes {
            major: Dim::Length,
            middle: Dim::Width,
            minor: Dim::Thickness,
        }
    }
}

static SOYBEAN: Soybean = Soybean;

#[test]
fn a_new_variety_plugs_in_without_editing_chufa() {
    let v: &'static dyn Variety = &SOYBEAN;
    assert!(
        Population::new(v, Generator::Relations).is_err(),
        "no Table 3 for soybean"
    );
    let pop = Population::new(v, Generator::Measured).unwrap();
    let s = summarize(v, &pop, MassModel::Ellipsoid, 2000, &mut rng(9));
    assert!((s.mean.length_mm - 7.6).abs() < 0.1);
    let d = SeedDescription {
        variety: v,
        size: mean_size(v),
        mass: MassMode::Ellipsoid,
    };
    let c = GreedyFilling.build(&d, 5, v.density_kg_m3(), 0).unwrap();
    assert_eq!(c.spheres.len(), 5);
    let t = material_table(v, ParameterSet::Calibrated).unwrap();
    assert!(t.missing_pair().is_none());
}
