//! The bulk rigs at CI size, checked on physical outcomes: shear strength rises with normal
//! stress and with seed–seed friction, the servo holds the stress, no seed leaves the box.

use chufa::execute;
use chufa::parallel::Threads;
use chufa_contact::PaperModel;
use chufa_contact::materials::{PMMA, SEED};
use chufa_core::glam::DVec3;
use chufa_core::{Clump, Interaction, WallShape, timestep::rayleigh_time_step};
use chufa_rigs::{DirectShear, Fill, Pour, Timing};
use chufa_seeds::{ParameterSet, Variety, material_table};

/// The sphere of the mean seed's volume: nine times cheaper than the 9-sphere model, and the
/// same box, servo and measurement.
fn sphere_seed(v: &dyn Variety) -> Clump {
    let d = v.dimensions();
    let d_eq = (d.length.mean_mm * d.width.mean_mm * d.thickness.mean_mm).cbrt() * 1e-3;
    Clump::sphere(0.5 * d_eq, v.density_kg_m3(), SEED)
}

struct Sheared {
    max_shear_kpa: f64,
    normal_kpa: f64,
    escaped: usize,
}

/// Jinong 1's calibrated table with seed–seed friction `mu` and rolling friction `mu_r`, its
/// equivalent spheres poured with Table 2's volume spread (0.23), and the fast profile's step.
fn jinong1_spheres(mu: f64, mu_r: f64, seed: u64) -> (chufa_core::MaterialTable, Pour, f64) {
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    let mut mats = material_table(v, ParameterSet::Calibrated).unwrap();
    let ss = mats.interaction(SEED, SEED).unwrap();
    mats.set_pair(
        SEED,
        SEED,
        Interaction::new(ss.restitution, mu, mu_r).unwrap(),
    )
    .unwrap();
    let pour = Pour::new(sphere_seed(v), 0.23, seed).unwrap();
    let dt = 0.3 * rayleigh_time_step(pour.smallest_radius(), mats.material(SEED).unwrap());
    (mats, pour, dt)
}

/// A direct shear of Jinong 1 spheres at `sigma_kpa` with seed–seed friction `mu`, sheared 8 mm
/// (the peak of these samples lies at 3–10 mm; CI size), fast profile.
fn shear(mu: f64, sigma_kpa: f64, seed: u64) -> Sheared {
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    // The calibrated rolling friction, 0.05 (Table 11).
    let (mats, pour, dt) = jinong1_spheres(mu, 0.05, seed);
    let mut rig = DirectShear::new(
        v,
        mats,
        PMMA,
        pour,
        sigma_kpa * 1e3,
        0.002,
        8e-3,
        Fill::Level,
        Timing::Settled,
        dt,
    )
    .unwrap();
    rig.shear_speed_m_s = rig.speed_for_inertial_number(5e-4).max(0.002);
    rig.limit_shear_dt_by_rolling_creep(chufa_rigs::MAX_ROLLING_CREEP);
    let one = Threads::new(1).unwrap();
    assert!(
        rig.shear_dt() < rig.dt,
        "the creep bound cuts these spheres' shear step"
    );
    let (mut escaped, mut switched) = (0, false);
    let (mut pour_off, mut load_off, mut load_steps) = (0, 0, 0);
    let (mut load_start, mut past_dose) = (None, 0);
    let sigma = sigma_kpa * 1e3;
    let out = execute(&mut rig, &PaperModel::default(), &one, |w, r| {
        let dt = w.config().dt;
        match r.phase() {
            "pour" => pour_off += usize::from(dt != r.dt),
            "load" => {
                load_steps += 1;
                load_off += usize::from(dt != r.shear_dt());
                let t0 = *load_start.get_or_insert(w.time());
                // Settled within 10 %, past the minimum load time and the paper profile's
                // creep dose: the load must have ended (the margins keep float ties out).
                past_dose += usize::from(
                    w.time() - t0 > 0.051
                        && ((r.filtered_normal_stress_pa() - sigma) / sigma).abs() < 0.099
                        && r.load_creep_dose_s2() > 1.0001 * chufa_rigs::PAPER_LOAD_CREEP_DOSE_S2,
                );
            }
            "shear" => switched = dt == r.shear_dt(),
            "done" => escaped = count_escaped(w),
            _ => {}
        }
        true
    })
    .unwrap();
    assert_eq!(pour_off, 0, "the pour runs at the pouring step");
    // The load creeps as the shear does (docs/validation.md section 5: loaded at the pouring
    // step these samples stood 8 % lower and sheared 10 % stronger than the paper profile's).
    // The rig switches in the control call after the step that began the load, so that step
    // alone is off; a load left at the pouring step would be off for thousands.
    assert!(
        load_steps > 100 && load_off <= 1,
        "{load_off} of {load_steps} load steps not at the shear step"
    );
    // Without the dose the load waits for the held stress to settle within 3 %, which a bed
    // creeping under the P servo's steady error reaches late: equivalent spheres at 100 kPa
    // loaded for up to 2 s and sank 3 mm (docs/validation.md section 5).
    assert_eq!(
        past_dose, 0,
        "the load went on past the paper profile's creep dose"
    );
    assert!(switched, "the world shears at the rig's shear step");
    let get = |k: &str| out.outputs.iter().find(|(kk, _)| *kk == k).unwrap().1;
    Sheared {
        max_shear_kpa: get("max_shear_stress_kpa"),
        normal_kpa: get("normal_stress_kpa"),
        escaped,
    }
}

use chufa_core::Rig;

/// Spheres whose centre lies outside both rings (with 1 % of tolerance for overlaps) or below
/// the bottom / above the plate.
fn count_escaped(w: &chufa_core::World<'_>) -> usize {
    let walls = w.walls();
    let (lower, upper) = match (walls[1].shape, walls[4].shape) {
        (WallShape::Cylinder { center: lc, .. }, WallShape::Cylinder { center: uc, .. }) => {
            (lc, uc)
        }
        _ => panic!("wall order changed"),
    };
    let r = match walls[1].shape {
        WallShape::Cylinder { radius, .. } => radius,
        _ => unreachable!(),
    };
    let plate = match walls[5].shape {
        WallShape::Plane { point, .. } => point.z,
        _ => unreachable!(),
    };
    let radial = |p: DVec3, c: DVec3| ((p - c) * DVec3::new(1.0, 1.0, 0.0)).length();
    w.spheres()
        .iter()
        .filter(|s| {
            let inside = if s.position.z < 0.01 {
                radial(s.position, lower) <= 1.01 * r
            } else {
                radial(s.position, upper) <= 1.01 * r
            };
            !(inside && s.position.z > 0.0 && s.position.z < plate)
        })
        .count()
}

#[test]
fn shear_strength_rises_with_normal_stress_and_the_servo_holds_it() {
    let low = shear(0.55, 50.0, 1);
    let high = shear(0.55, 200.0, 1);
    // The servo's mean stress while shearing: within 3 % (its filtered error rattles by about
    // ±7 % at single steps, the mean over thousands of steps is far tighter).
    for (s, want) in [(&low, 50.0), (&high, 200.0)] {
        assert!(
            (s.normal_kpa - want).abs() < 0.03 * want,
            "held {} kPa for {want}",
            s.normal_kpa
        );
        assert_eq!(s.escaped, 0, "seeds left the box");
    }
    // Frictional strength grows with the normal stress. Not in proportion: peaks of a
    // seven-seed-wide sample carry a stress-independent part (seeds caught at the ring edges,
    // the peak of fluctuations), an apparent cohesion of about 20 kPa for these spheres (Table 6
    // measures 6.9-14.5 kPa on real seeds), which gives τ(200)/τ(50) of about 2 here. A
    // strength that did not follow the stress (a broken servo, a shear force read from the
    // wrong walls) stays near 1; 1.5 separates the two.
    assert!(
        high.max_shear_kpa > 1.5 * low.max_shear_kpa,
        "τ(200) = {}, τ(50) = {}",
        high.max_shear_kpa,
        low.max_shear_kpa
    );
    // The strength ratio τ/σ is a friction coefficient of the sample: between the rolling-limited
    // lower bound and the seed–seed value plus interlocking (0.1 .. 1.2).
    for s in [&low, &high] {
        let ratio = s.max_shear_kpa / s.normal_kpa;
        assert!((0.1..1.2).contains(&ratio), "τ/σ = {ratio}");
    }
}

#[test]
fn shear_strength_rises_with_seed_seed_friction() {
    // Four pours each: one pour's peak scatters by 10-15 % (measured, equivalent spheres at
    // 100 kPa), so the mean of four by about 6 % and the ratio of two means by about 9 %.
    // Measured at these seeds: 0.15 -> 52.6 kPa, 0.55 -> 66.2 kPa, a ratio of 1.26 (1.27 while
    // the load waited for 3 % before session 33, 1.33 at the pouring step before 32; EDEM's
    // Table 10 rises 2.42x over the same range with 9-sphere seeds at 200 kPa). Friction that
    // did nothing would give 1.00 ± 0.09; 1.2 (the single-pour bound of before) lies over two
    // of those deviations above it.
    let mean = |mu: f64| {
        (1..=4)
            .map(|s| shear(mu, 100.0, s).max_shear_kpa)
            .sum::<f64>()
            / 4.0
    };
    let (smooth, rough) = (mean(0.15), mean(0.55));
    eprintln!("mean peak: mu_s 0.15 {smooth:.1} kPa, 0.55 {rough:.1} kPa");
    assert!(
        rough > 1.2 * smooth,
        "mean τ(μs 0.55) = {rough}, mean τ(μs 0.15) = {smooth}"
    );
}

#[test]
fn bad_direct_shear_parameters_are_refused_with_the_field() {
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    let mats = material_table(v, ParameterSet::Calibrated).unwrap();
    let pour = || Pour::new(sphere_seed(v), 0.2, 1).unwrap();
    let mass = DirectShear::default_sample_mass(v.density_kg_m3());
    let try_new = |sigma: f64, speed: f64, disp: f64, mass: f64, pour: Pour| {
        DirectShear::new(
            v,
            mats.clone(),
            PMMA,
            pour,
            sigma,
            speed,
            disp,
            Fill::Mass(mass),
            Timing::Settled,
            1e-6,
        )
        .err()
        .map(|e| e.field)
    };
    assert_eq!(
        try_new(-5e3, 0.002, 0.01, mass, pour()),
        Some("normal_stress_kpa")
    );
    assert_eq!(
        try_new(200e3, 0.0, 0.01, mass, pour()),
        Some("shear_speed_m_s")
    );
    assert_eq!(
        try_new(200e3, 0.002, 0.05, mass, pour()),
        Some("shear_displacement_mm")
    );
    assert_eq!(
        try_new(200e3, 0.002, 0.01, 1e-4, pour()),
        Some("sample_mass_g")
    );
    // A seed too large for the box: a 32 mm sphere in a 61.8 mm box.
    let big = Pour::new(Clump::sphere(0.016, 1340.0, SEED), 0.0, 1).unwrap();
    assert_eq!(
        try_new(200e3, 0.002, 0.01, mass, big),
        Some("seed size (reach, mm)")
    );
    assert!(Pour::new(sphere_seed(v), 0.5, 1).is_err(), "cv_volume 0.5");
}

#[test]
fn annulus_wall_is_a_flat_ring_with_rounded_edges() {
    // Closed form: above the ring the distance is the height; over the hole it is the distance
    // to the inner edge circle; beyond the outer edge, to the outer circle.
    let ring = WallShape::Annulus {
        center: DVec3::ZERO,
        normal: DVec3::Z,
        inner_radius: 0.03,
        outer_radius: 0.05,
    };
    let above = ring.proximity(DVec3::new(0.04, 0.0, 0.002), 1.0).unwrap();
    assert!((above.distance - 0.002).abs() < 1e-15);
    assert!((above.normal - DVec3::Z).length() < 1e-12);
    let below = ring.proximity(DVec3::new(0.0, 0.04, -0.003), 1.0).unwrap();
    assert!((below.distance - 0.003).abs() < 1e-15);
    assert!((below.normal + DVec3::Z).length() < 1e-12);
    let hole = ring.proximity(DVec3::new(0.028, 0.0, 0.0015), 1.0).unwrap();
    assert!((hole.distance - (0.002f64).hypot(0.0015)).abs() < 1e-15);
    let outside = ring.proximity(DVec3::new(0.0, -0.053, 0.004), 1.0).unwrap();
    assert!((outside.distance - 0.005).abs() < 1e-15);
    // Geometry is checked when a wall is added: a ring whose hole is wider than itself, a
    // normal that is not a unit vector.
    let bad_ring = WallShape::Annulus {
        center: DVec3::ZERO,
        normal: DVec3::Z,
        inner_radius: 0.05,
        outer_radius: 0.03,
    };
    assert_eq!(bad_ring.check().unwrap_err().field, "annulus outer radius");
    let tilted = WallShape::Annulus {
        center: DVec3::ZERO,
        normal: DVec3::new(0.0, 0.0, 2.0),
        inner_radius: 0.03,
        outer_radius: 0.05,
    };
    assert_eq!(tilted.check().unwrap_err().field, "annulus normal");
    assert!(ring.check().is_ok());
}

/// An open PMMA box of Jinong 1 spheres with seed–seed friction `mu` and rolling friction
/// `mu_r`, fast profile.
fn open_box(size: DVec3, fill: f64, mu: f64, mu_r: f64, seed: u64) -> chufa_rigs::OpenBox {
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    let (mats, pour, dt) = jinong1_spheres(mu, mu_r, seed);
    let mass = fill * v.density_kg_m3() * size.x * size.y * size.z;
    chufa_rigs::OpenBox::new(mats, PMMA, pour, size, mass, 0.5, dt).unwrap()
}

fn output(out: &chufa::Outcome, key: &str) -> f64 {
    out.outputs.iter().find(|(k, _)| *k == key).unwrap().1
}

/// Angle of repose (°) and mass left in the box (g).
fn pile(mu: f64, mu_r: f64, seed: u64) -> (f64, f64) {
    // A 60 mm cube (half the paper's, about 270 seeds): CI size.
    let b = open_box(DVec3::splat(0.06), 0.55, mu, mu_r, seed);
    let mut rig = chufa_rigs::Pile::new(b, 1.0).unwrap();
    let one = Threads::new(1).unwrap();
    let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
    // The pour (0.55 of the box, the spheres pack at about 0.5) overflowed and was struck level
    // before the baffle rose: the heap struck off is positive, and no top-up was needed.
    let struck = output(&out, "struck_mass_g");
    assert!(struck > 0.0, "struck {struck} g");
    assert_eq!(output(&out, "top_ups"), 0.0);
    // Every settling phase, the run-out included, ended with the seeds at rest.
    assert_eq!(output(&out, "phases_timed_out"), 0.0);
    (
        output(&out, "angle_of_repose_deg"),
        output(&out, "mass_in_box_g"),
    )
}

#[test]
fn angle_of_repose_rises_with_friction_and_rolling_resistance_holds_seeds_back() {
    // Measured on three pours each: μs 0.1 gives 18.8°/14.7°/15.7° (35.2/33.5/35.9 g left),
    // μs 0.8 32.1°/30.7°/33.2° (59.1/60.1/60.9 g); μs 0.8 with μr 0.3 keeps 74.5-75.9 g, a
    // heap that barely runs out (its few slope cells give no usable line). The 60 mm box is
    // seven seeds wide, so single pours spread by about ±3°; the 13° the friction moves the
    // angle and the 15 g the rolling resistance moves the mass stand far above that.
    let (smooth, m_smooth) = pile(0.1, 0.05, 1);
    let (rough, m_rough) = pile(0.8, 0.05, 1);
    let (_, m_rolling) = pile(0.8, 0.3, 1);
    // Without rolling resistance spheres roll: however rough, the heap runs flat.
    let (rolling_free, _) = pile(0.8, 0.0, 1);
    assert!(rough > smooth + 8.0, "μs 0.8: {rough}°, μs 0.1: {smooth}°");
    assert!(
        rough > rolling_free + 8.0,
        "μr 0.05: {rough}°, μr 0: {rolling_free}°"
    );
    assert!(
        m_smooth < m_rough && m_rough + 5.0 < m_rolling,
        "mass left {m_smooth} < {m_rough} < {m_rolling} g"
    );
    // The range of cohesionless grains' angles of repose, 10° (near-frictionless) to 45°.
    for a in [smooth, rough] {
        assert!((10.0..45.0).contains(&a), "angle {a}°");
    }
}

#[test]
fn bulk_density_lies_between_loose_and_close_packing() {
    let b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.65, 0.55, 0.05, 1);
    let mut rig = chufa_rigs::BulkDensity::new(b);
    let one = Threads::new(1).unwrap();
    let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
    let phi = output(&out, "solid_fraction");
    // Frictional spheres pack randomly at 0.55 (loose, μ → ∞) to 0.64 (close); a box five to six
    // seeds wide loses 10-20 % to the looser layers at its walls and the scraped top (the
    // full-size 75 mm box gives 0.47), so 0.35 to 0.64.
    assert!((0.35..0.64).contains(&phi), "solid fraction {phi}");
    let rho = output(&out, "bulk_density_kg_m3");
    assert!((rho - phi * 1340.0).abs() < 1e-9 * rho);
    // The pour overflowed (0.65 poured against about 0.5 kept), so the scraper struck a heap.
    // Struck plus kept is the mass that settled over the box, at most what was poured: the pour
    // draws whole seeds up to the mass, one seed (under 0.5 g of 98 g) over it at most.
    let poured = 0.65 * 1340.0 * 0.05 * 0.05 * 0.045 * 1e3;
    let struck = output(&out, "struck_mass_g");
    let kept = output(&out, "mass_in_box_g");
    assert!(struck > 0.1 * poured, "struck {struck} g of {poured} g");
    assert!(
        struck + kept <= poured * 1.01,
        "{struck} + {kept} > {poured} g"
    );
    assert_eq!(output(&out, "phases_timed_out"), 0.0);
    assert_eq!(output(&out, "top_ups"), 0.0);

    // A pour of 0.3 of the box volume settles far below the rim: without top-ups the run stops
    // in the short phase with no output, instead of reporting 0.3 × the seed density as a bulk
    // density.
    let mut b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.3, 0.55, 0.05, 1);
    b.max_top_ups = 0;
    let mut rig = chufa_rigs::BulkDensity::new(b);
    let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
    assert!(out.outputs.is_empty(), "{:?}", out.outputs);
    assert_eq!(chufa_core::Rig::phase(&rig), chufa_rigs::bulk::SHORT_PHASE);

    // With its top-ups (the default) a pour of 0.4, short by itself, is filled up until it
    // overflows (the top-ups may add half of it: 0.6 in all), and the box then holds what a
    // pour that overflowed at once holds: the packing is the seeds', not the pour's. The pour-to-pour sd of this box's solid fraction is about 1 % (the full-size box:
    // 636.6 ± 6.2 kg/m³ over three seeds); the topped bed's upper layers settle onto a bed at rest
    // instead of falling with it, so 5 % is allowed.
    let b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.4, 0.55, 0.05, 1);
    let mut rig = chufa_rigs::BulkDensity::new(b);
    let topped = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
    let n = output(&topped, "top_ups");
    assert!((1.0..=3.0).contains(&n), "{n} top-ups");
    assert!(output(&topped, "struck_mass_g") > 0.0);
    let phi_topped = output(&topped, "solid_fraction");
    assert!(
        (phi_topped - phi).abs() < 0.05 * phi,
        "topped {phi_topped} against {phi}"
    );

    // More top-ups allowed may pour more: the 0.3 pour, which three top-ups (at most 0.15 more)
    // cannot be sure to fill, overflows with ten (at most 0.5 more).
    let mut b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.3, 0.55, 0.05, 1);
    b.max_top_ups = 10;
    let mut rig = chufa_rigs::BulkDensity::new(b);
    let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
    assert!(output(&out, "top_ups") >= 1.0);
    assert!(output(&out, "struck_mass_g") > 0.0);
}

#[test]
fn seeds_that_fall_off_the_box_leave_without_touching_what_stays() {
    // The struck heap falls off the box and leaves the run 25 mm below it; kept on the catch
    // floor instead, it touches nothing in the box, so the result is the same to the bit (a
    // removed seed still in contact with one in the box would change it).
    let run = |gone_depth_m: f64| {
        let mut b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.65, 0.55, 0.05, 1);
        b.gone_depth_m = gone_depth_m;
        let mut rig = chufa_rigs::BulkDensity::new(b);
        let one = Threads::new(1).unwrap();
        let mut bodies = 0;
        let out = execute(&mut rig, &PaperModel::default(), &one, |w, _| {
            bodies = w.bodies().len();
            true
        })
        .unwrap();
        (out.outputs, bodies)
    };
    let (kept, all) = run(f64::INFINITY);
    let (left, fewer) = run(chufa_rigs::bulk::GONE_DEPTH_M);
    assert_eq!(kept, left);
    // The struck heap (about a fifth of the pour) did leave.
    assert!(
        (fewer as f64) < 0.95 * all as f64,
        "{fewer} seeds left of {all}"
    );
}

#[test]
fn a_removal_depth_short_of_a_seeds_reach_below_the_floor_is_refused() {
    // Less than a seed's reach below the floor (here 4.43 mm × ∛(1 + 2.5 × 0.23) = 5.15 mm, the
    // largest sphere of the spread) a removed seed could still touch the box, above it the
    // removal would delete seeds resting in it, and NaN would silently keep every seed. Each
    // names the field before a step is taken; 5 mm tests the bound, not the mean radius.
    for bad in [0.0, 0.004, 0.005, -0.01, f64::NAN] {
        let mut b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.65, 0.55, 0.05, 1);
        b.gone_depth_m = bad;
        let mut rig = chufa_rigs::BulkDensity::new(b);
        let one = Threads::new(1).unwrap();
        let mut stepped = false;
        let e = execute(&mut rig, &PaperModel::default(), &one, |_, _| {
            stepped = true;
            true
        })
        .err()
        .unwrap_or_else(|| panic!("gone_depth_m = {bad} was accepted"));
        assert!(e.to_string().contains("gone_depth_m"), "{bad}: {e}");
        assert!(!stepped, "{bad}: the run stepped before refusing");
    }
}

#[test]
fn a_settling_phase_cut_off_at_its_limit_is_counted_not_taken_for_rest() {
    let b = open_box(DVec3::new(0.05, 0.05, 0.045), 0.65, 0.55, 0.05, 1);
    let mut rig = chufa_rigs::BulkDensity::new(b);
    let one = Threads::new(1).unwrap();
    let mut seen = None;
    // 2000 steps (19 ms) into the pour the seeds fall at about 0.2 m/s, far above the rest
    // criterion's 0.01 m/s: a phase begun 3.5 s earlier is cut off (Some(false)), one begun
    // 50 ms earlier goes on (None, under the 0.1 s minimum).
    execute(&mut rig, &PaperModel::default(), &one, |w, r| {
        if w.step_count() < 2000 {
            return true;
        }
        let (b, t) = (&r.open_box, w.time());
        seen = Some((
            b.phase_end(w, t - 3.5),
            b.phase_end(w, t - 0.05),
            b.at_rest(w),
        ));
        false
    })
    .unwrap();
    assert_eq!(seen, Some((Some(false), None, false)));
}

#[test]
fn a_column_of_one_size_falls_without_gaining_energy() {
    // Seeds released at rest can move only as fast as gravity makes them: their kinetic
    // energy (translation and rotation) never exceeds the potential energy they have lost.
    // Seeds of one size (a volume spread of 0, `size_spread = 0`) used to start on a lattice
    // too tight for its jitter, up to 15 % of a radius deep in each other, and the column blew
    // apart (0.29 J after 25 ms against 0.007 J of free fall). Spaced for a spread of 0.15 no
    // pair starts in contact; the 2 % allows for the integrator.
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    let (mats, _, dt) = jinong1_spheres(0.55, 0.05, 1);
    let size = DVec3::splat(0.06);
    let mass = 0.8 * v.density_kg_m3() * size.x * size.y * size.z;
    let pour = Pour::new(sphere_seed(v), 0.0, 1).unwrap();
    let b = chufa_rigs::OpenBox::new(mats, PMMA, pour, size, mass, 0.5, dt).unwrap();
    let mut rig = chufa_rigs::Pile::new(b, 1.0).unwrap();
    let one = Threads::new(1).unwrap();
    // Energies from the first call on: (Σ m z, kinetic energy) then, and the largest excess
    // of kinetic energy gained over 1.02 × the potential energy lost, with both and the time.
    let mut start: Option<(f64, f64)> = None;
    let mut worst: Option<(f64, f64, f64, f64)> = None;
    let mut last = (0.0, 0.0);
    execute(&mut rig, &PaperModel::default(), &one, |w, _| {
        let (mut mz, mut ke) = (0.0, 0.0);
        for b in w.bodies() {
            mz += b.mass * b.position.z;
            ke += b.kinetic_energy();
        }
        let (mz0, ke0) = *start.get_or_insert((mz, ke));
        let (gained, lost) = (ke - ke0, -w.config().gravity.z * (mz0 - mz));
        let excess = gained - 1.02 * lost;
        if worst.is_none_or(|x| excess > x.0) {
            worst = Some((excess, gained, lost, w.time()));
        }
        last = (gained, lost);
        // 40 ms: the column's lowest layers reach the floor.
        w.time() < 0.04
    })
    .unwrap();
    let (excess, gained, lost, t) = worst.unwrap();
    assert!(
        excess <= 0.0,
        "kinetic energy gained {gained} J against {lost} J of potential energy lost at t = {t} s"
    );
    // And the column did fall, most of its lost energy still motion (few seeds have landed).
    let (gained, lost) = last;
    eprintln!("after 40 ms: {gained} J gained, {lost} J lost");
    assert!(lost > 0.0 && gained > 0.5 * lost, "{gained} J of {lost} J");
}
