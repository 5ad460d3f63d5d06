//! The seed-meter rig (issue 8): the ISO 7256-1 indices on constructed spacings, and the
//! meter's physics at CI size (60 Jinong 1 equivalent spheres, 2 disc revolutions, 0.3 of the
//! Rayleigh step): suction that beats the seed's weight carries seeds to the cut-off and sows
//! them one per hole at the hole period; without vacuum nothing is carried; bad settings are
//! refused with the field named.

use chufa::{Capacity, HeapStorage};
use chufa_contact::PaperModel;
use chufa_core::{Error, Rig, World, run_rig};
use chufa_rigs::seed_meter::{SeedMeter, SeedMeterParams, iso_indices};

/// Run `rig` to the end with its suction hook, serially.
fn run(rig: &mut SeedMeter) {
    run_on(rig, &chufa::parallel::Threads::new(1).unwrap());
}

/// Run `rig` to the end with its suction hook on `threads`.
fn run_on(rig: &mut SeedMeter, threads: &chufa::parallel::Threads) {
    let (bodies, spheres) = rig.capacity();
    let mut storage = HeapStorage::new(Capacity::for_particles(bodies, spheres));
    let mut world = World::new(storage.buffers(), rig.config(), rig.materials().unwrap()).unwrap();
    rig.setup(&mut world).unwrap();
    let mut hooks = rig.suction();
    let max = rig.max_steps(&world);
    let model = PaperModel::default();
    run_rig(rig, &mut world, &model, &mut hooks, threads, max, |_, _| {
        true
    })
    .unwrap();
    assert_eq!(rig.phase(), "done", "the run ended before its window");
}

fn out(rig: &SeedMeter, k: &str) -> f64 {
    rig.output(k).unwrap_or_else(|| panic!("no output {k}"))
}

/// The default meter (30 rpm, 12 holes of 5 mm, 60 mm pitch radius, cut-off at 90°, 6 km/h,
/// 60 seeds, 2 revolutions) at `vacuum_kpa`, Jinong 1 equivalent spheres.
fn meter(vacuum_kpa: f64) -> SeedMeter {
    let p = SeedMeterParams {
        vacuum_kpa,
        ..SeedMeterParams::default()
    };
    SeedMeter::with_variety(&chufa_seeds::Jinong1, p, 1).unwrap()
}

fn report(rig: &SeedMeter) {
    for o in rig.outputs() {
        eprintln!("{} = {:?}", o.key, rig.output(o.key));
    }
}

#[test]
fn iso_indices_of_constructed_spacings() {
    // X_ref = 100. Multiples (≤ 50): 40, 50. Misses (> 150): 160, 200. Singles: 100, 90, 110,
    // 150 (the upper bound is a single), 120, 80.
    let s = [
        100.0, 90.0, 110.0, 40.0, 50.0, 160.0, 150.0, 200.0, 120.0, 80.0,
    ];
    let i = iso_indices(&s, 100.0);
    assert_eq!(
        (i.spacings, i.singles, i.multiples, i.misses),
        (10, 6, 2, 2)
    );
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
    assert!(close(i.quality_of_feed_index, 60.0));
    assert!(close(i.multiples_index, 20.0));
    assert!(close(i.miss_index, 20.0));
    // Singles: mean 650/6; squared deviations sum to 3083 1/3, over n − 1 = 5: 616 2/3.
    let mean = 650.0 / 6.0;
    let sd = (3083.0_f64 + 1.0 / 3.0).sqrt() / 5.0_f64.sqrt();
    assert!(close(i.mean_single, mean));
    assert!(close(i.precision, 100.0 * sd / mean), "{}", i.precision); // 22.92 %
    assert!(
        close(i.precision_of_nominal, sd),
        "{}",
        i.precision_of_nominal
    ); // 24.83 %
    assert!(close(i.mean, 110.0));
    // Perfect sowing: every spacing nominal.
    let p = iso_indices(&[0.25; 8], 0.25);
    assert_eq!((p.quality_of_feed_index, p.precision), (100.0, 0.0));
    // One empty hole between two seeds is a spacing of 2 X_ref: a miss; two seeds from one
    // hole a spacing near 0: a multiple. Three spacings: 1/3 each.
    let q = iso_indices(&[2.0, 0.01, 1.0], 1.0);
    for v in [q.quality_of_feed_index, q.multiples_index, q.miss_index] {
        assert!(close(v, 100.0 / 3.0));
    }
    // Fewer than two singles: no precision; no spacings: no indices.
    assert!(q.precision.is_nan());
    assert!(iso_indices(&[], 1.0).quality_of_feed_index.is_nan());
}

#[test]
fn enough_vacuum_carries_seeds_to_the_cut_off_and_sows_them() {
    let mut rig = meter(6.0);
    let t = std::time::Instant::now();
    run(&mut rig);
    eprintln!("6 kPa: {:?}", t.elapsed());
    report(&rig);
    // 6 kPa on a 5 mm hole: 0.118 N, 25 times the 4.8 mN weight of a 0.49 g seed; the
    // friction it adds (μ = 0.40 on steel) carries the seed as well.
    assert!(out(&rig, "suction_force_n") > 10.0 * out(&rig, "seed_weight_n"));
    // 12 holes × 2 revolutions pass the cut-off in the window; at least half must carry a seed
    // (measured: see the report; a real meter reaches 90 %).
    let released = out(&rig, "seeds_released");
    assert!(released >= 0.5 * 12.0 * 2.0, "released {released}");
    assert!(out(&rig, "quality_of_feed_index") > 50.0);
    // Every released seed reaches the ground in the window shifted by the fall time: landings
    // and releases differ by at most the seeds in flight at the window's two edges.
    assert!((out(&rig, "seeds_landed") - released).abs() <= 2.0);
    // A suction below the seed's weight cannot lift it out of the bed: at 0.2 kPa the pull is
    // 3.9 mN against 4.8 mN, and even its whole magnitude as lift (the friction it allows,
    // μ = 0.40, plus its in-plane pull towards a hole the seed lags behind, at most ~0.7 of it)
    // stays below the weight, so no hole carries a seed to the cut-off.
    let mut weak = meter(0.2);
    run(&mut weak);
    report(&weak);
    assert!(out(&weak, "suction_force_n") < out(&weak, "seed_weight_n"));
    assert_eq!(out(&weak, "seeds_released"), 0.0);
}

#[test]
fn without_vacuum_no_seed_is_carried() {
    let mut rig = meter(0.0);
    run(&mut rig);
    report(&rig);
    assert_eq!(out(&rig, "seeds_released"), 0.0);
    assert_eq!(out(&rig, "seeds_landed"), 0.0);
    assert_eq!(out(&rig, "miss_index"), 100.0);
    assert_eq!(out(&rig, "quality_of_feed_index"), 0.0);
    assert!(rig.releases().is_empty() && rig.landings().is_empty());
}

#[test]
fn singles_are_released_and_sown_at_the_hole_period() {
    let mut rig = meter(4.0);
    run(&mut rig);
    report(&rig);
    let period = 60.0 / (30.0 * 12.0);
    assert_eq!(out(&rig, "nominal_release_interval_s"), period);
    // Releases happen at the step a hole crosses the cut-off, so consecutive singles lie a hole
    // period apart to within one time step (1e-5 s of 0.167 s: 6e-5 relative); 0.1 % allows it.
    let t_single = out(&rig, "mean_single_release_interval_s");
    assert!(
        (t_single / period - 1.0).abs() < 1e-3,
        "single release interval {t_single} s vs {period} s"
    );
    let mut iv = [0.0; 512];
    let n = rig.release_intervals_s(&mut iv);
    assert!(n >= 5, "{n} release intervals");
    // On the ground the singles' mean spacing is the nominal 277.8 mm to within 20 %: the
    // spacing is v × release interval plus the difference of two seeds' fall (a seed's fall time
    // and its drift along x vary with how it leaves the disc: a few ms and mm, i.e. ~1-3 % of the
    // spacing, see `precision`), and singles are by definition within ±50 %; 20 % is a bound that
    // fails only if the release clock or the ground frame is wrong.
    let nominal = out(&rig, "nominal_spacing_mm");
    assert!((nominal - 6.0 / 3.6 * period * 1e3).abs() < 1e-9);
    let mut sp = [0.0; 200];
    let k = rig.spacings_m(&mut sp);
    let iso = iso_indices(&sp[..k], nominal * 1e-3);
    assert!(iso.singles >= 3, "{} singles", iso.singles);
    let m = iso.mean_single * 1e3;
    assert!(
        (m / nominal - 1.0).abs() < 0.2,
        "singles' mean spacing {m} mm"
    );
    assert!(out(&rig, "precision") < 10.0);
    // Landings belong to released seeds: each landed seed's release precedes its landing by
    // about the nominal fall time (0.15 m from rest with the disc's 0.19 m/s: 0.157 s).
    let tf = rig.nominal_fall_time_s();
    for l in rig.landings() {
        if l.release_time_s.is_nan() {
            continue;
        }
        let fall = l.landing_time_s - l.release_time_s;
        assert!((fall / tf - 1.0).abs() < 0.25, "fall {fall} s vs {tf} s");
    }
}

#[test]
fn bad_parameters_are_refused_with_the_field_named() {
    let try_with = |f: &dyn Fn(&mut SeedMeterParams)| {
        let mut p = SeedMeterParams::default();
        f(&mut p);
        match SeedMeter::with_variety(&chufa_seeds::Jinong1, p, 1) {
            Err(Error::Param(e)) => e.field,
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => "accepted",
        }
    };
    assert_eq!(try_with(&|_| {}), "accepted");
    assert_eq!(try_with(&|p| p.disc_rpm = -10.0), "disc_rpm");
    assert_eq!(try_with(&|p| p.disc_rpm = f64::NAN), "disc_rpm");
    assert_eq!(try_with(&|p| p.holes = 0), "holes");
    // 40 holes on a 60 mm pitch circle are 9.4 mm apart: their seeds would touch.
    assert_eq!(try_with(&|p| p.holes = 40), "holes");
    // A hole as large as the seed (8.9 mm) cannot be covered by it.
    assert_eq!(try_with(&|p| p.hole_diameter_mm = 9.0), "hole_diameter_mm");
    assert_eq!(try_with(&|p| p.hole_diameter_mm = 0.0), "hole_diameter_mm");
    assert_eq!(try_with(&|p| p.pitch_radius_mm = 20.0), "pitch_radius_mm");
    assert_eq!(try_with(&|p| p.vacuum_kpa = -1.0), "vacuum_kpa");
    assert_eq!(
        try_with(&|p| p.cutoff_angle_deg = 170.0),
        "cutoff_angle_deg"
    );
    assert_eq!(try_with(&|p| p.travel_speed_kmh = 0.0), "travel_speed_kmh");
    assert_eq!(try_with(&|p| p.drop_height_mm = 50.0), "drop_height_mm");
    assert_eq!(try_with(&|p| p.seeds = 5), "seeds");
    assert_eq!(try_with(&|p| p.seeds = 1000), "seeds");
    assert_eq!(try_with(&|p| p.revolutions = 0.0), "revolutions");
    assert_eq!(
        try_with(&|p| p.capture_margin_mm = -1.0),
        "capture_margin_mm"
    );
}

#[test]
fn events_are_deterministic_across_thread_counts() {
    // Half a revolution after the lead-in: 6 holes pass the cut-off. The hook runs after the
    // core's canonical force sum, so one and two threads give the same bits.
    let p = SeedMeterParams {
        revolutions: 0.5,
        ..SeedMeterParams::default()
    };
    let mut a = SeedMeter::with_variety(&chufa_seeds::Jinong1, p, 7).unwrap();
    let mut b = a.clone();
    run(&mut a);
    run_on(&mut b, &chufa::parallel::Threads::new(2).unwrap());
    assert!(!a.releases().is_empty(), "no release to compare");
    assert_eq!(a.releases(), b.releases());
    // Bitwise (a seed never held has a NaN release time).
    let bits = |r: &SeedMeter| -> Vec<[u64; 4]> {
        r.landings()
            .iter()
            .map(|l| {
                [
                    l.release_time_s,
                    l.landing_time_s,
                    l.x_m,
                    l.ground_position_m,
                ]
                .map(f64::to_bits)
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    eprintln!(
        "{} releases, {} landings identical",
        a.releases().len(),
        a.landings().len()
    );
}
