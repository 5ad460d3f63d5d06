//! The controller simulator on the host: the travel speed ramps from 6 to 10 km/h over 10 s of
//! simulated time while the PI controller holds the nominal seed spacing; the simulation lives in
//! a `static` (a `std::sync::Mutex`, whose `new` is `const`, as `MeterStorage::new` is). Prints
//! the memory the state takes, the peak contacts and the wall time per simulated millisecond.

use chufa_rigs::seed_meter::{SeedMeterParams, iso_indices};
use chufa_seed_meter_controller::{CONTROL_PERIOD_S, ControllerSim, MeterStorage, ramp_kmh};
use std::sync::Mutex;
use std::time::Instant;

/// The whole world's storage, in a `static`, without `unsafe`.
static STORAGE: Mutex<MeterStorage> = Mutex::new(MeterStorage::new());

/// Default meter (12 holes, 30 rpm at 6 km/h: X_ref = 277.8 mm), 6 kPa so that nearly every hole
/// carries a seed, measured over 20 revolutions (the rig's own window is not used here).
fn params() -> SeedMeterParams {
    SeedMeterParams {
        vacuum_kpa: 6.0,
        revolutions: 20.0,
        ..SeedMeterParams::default()
    }
}

/// Hold 6 km/h until `t0`, ramp to 10 km/h over `ramp` s, hold until `end`; returns the periods
/// run.
fn drive(sim: &mut ControllerSim<'_>, t0: f64, ramp: f64, end: f64) -> usize {
    let periods = (end / CONTROL_PERIOD_S).round() as usize;
    for k in 0..periods {
        let t = k as f64 * CONTROL_PERIOD_S;
        sim.set_travel_speed_kmh(ramp_kmh(t, t0, ramp, 6.0, 10.0))
            .unwrap();
        sim.step_period().unwrap();
    }
    periods
}

#[test]
fn the_controller_holds_the_spacing_through_a_6_to_10_kmh_ramp() {
    let mut storage = STORAGE.lock().unwrap();
    let mut sim = ControllerSim::new(&mut storage, params(), 1).unwrap();
    let (t0, ramp, end) = (2.5, 10.0, 15.0);
    let nominal = sim.rig().nominal_spacing_m();
    let rpm_start = sim.rig().disc_rpm();
    let clock = Instant::now();
    let periods = drive(&mut sim, t0, ramp, end);
    let wall = clock.elapsed();
    let rig = sim.rig();
    let rpm_end = rig.disc_rpm();
    let mem = ControllerSim::memory();
    eprintln!(
        "memory: {} bytes in all (storage {}, world {}, rig {}, hook {})",
        mem.total, mem.storage, mem.world, mem.rig, mem.hook
    );
    eprintln!(
        "peak contacts {}; {} steps per 1 ms period; wall time {:.3} ms per simulated ms \
         ({:.1} s for {:.1} s simulated)",
        sim.peak_contacts(),
        sim.steps_per_period(),
        wall.as_secs_f64() * 1e3 / periods as f64,
        wall.as_secs_f64(),
        periods as f64 * CONTROL_PERIOD_S
    );
    eprintln!(
        "releases {} (lost {}), landings {}, recycled {}, dropped before the cut-off {}",
        rig.releases().len(),
        rig.releases_lost(),
        rig.landings().len(),
        rig.recycled(),
        rig.dropped()
    );
    assert_eq!(rig.releases_lost(), 0);
    // Release spacings (ground travel between consecutive releases) over the whole run, and
    // those after the ramp has ended (plus 0.5 s for the controller to settle).
    let rel = rig.releases();
    let spacing = |w: &[chufa_rigs::Release]| -> Vec<f64> {
        w.windows(2)
            .map(|p| p[1].travel_m - p[0].travel_m)
            .collect()
    };
    let all: Vec<f64> = spacing(rel);
    let iso = iso_indices(&all, nominal);
    eprintln!(
        "whole run, release spacings: {} spacings, quality of feed {:.1} %, multiples {:.1} %, \
         misses {:.1} %, precision {:.2} %",
        iso.spacings, iso.quality_of_feed_index, iso.multiples_index, iso.miss_index, iso.precision
    );
    let first_after = rel.partition_point(|r| r.time_s < t0 + ramp + 0.5);
    let after = spacing(&rel[first_after.saturating_sub(1)..]);
    let iso_after = iso_indices(&after, nominal);
    let error = iso_after.mean_single / nominal - 1.0;
    eprintln!(
        "after the ramp: {} spacings, {} singles, mean single {:.2} mm vs nominal {:.2} mm \
         (error {:+.4} %); rpm {:.3} -> {:.3} (ratio {:.5}, 10/6 = {:.5})",
        iso_after.spacings,
        iso_after.singles,
        iso_after.mean_single * 1e3,
        nominal * 1e3,
        100.0 * error,
        rpm_start,
        rpm_end,
        rpm_end / rpm_start,
        10.0 / 6.0
    );
    // On the ground (information only): spacings of the landings after the ramp, sorted along
    // the row; they add the differences of the seeds' falls to the release spacings.
    let mut xs: Vec<f64> = rig
        .landings()
        .iter()
        .filter(|l| l.release_time_s >= t0 + ramp + 0.5)
        .map(|l| l.ground_position_m)
        .collect();
    xs.sort_by(f64::total_cmp);
    let ground: Vec<f64> = xs.windows(2).map(|p| p[1] - p[0]).collect();
    let g = iso_indices(&ground, nominal);
    eprintln!(
        "after the ramp, on the ground: {} spacings, mean single {:.2} mm, precision {:.2} %",
        g.spacings,
        g.mean_single * 1e3,
        g.precision
    );
    // Bound: 2 % of X_ref. A release happens at the step its hole passes the cut-off, so a
    // spacing is the travel over one hole period to within one time step (≤ 1e-5 s of 0.12 s:
    // 1e-4 relative); the disc speed follows the travel speed within one 1 ms period (the
    // feed-forward), which is 1/120 of a hole period at 50 rpm and averages out over a mean; the
    // PI correction is bounded by its limit and decays with 10 releases. 2 % is far above these
    // and fails if the phase integration, the travel integration or the loop sign is wrong
    // (a disc left at 30 rpm would sow at 10/6 X_ref: +67 %).
    // 2 s at 50 rpm pass 20 holes; at 6 kPa about 80 % carry a seed (measured: 10 singles of
    // 14 spacings); 6 singles make a mean.
    assert!(
        iso_after.singles >= 6,
        "{} singles after the ramp",
        iso_after.singles
    );
    assert!(error.abs() < 0.02, "spacing error {error}");
    // The controller changed the disc speed: 30 rpm at 6 km/h, 50 rpm at 10 km/h; the PI
    // correction is within ±2 % at the end (the spacing error above), so the ratio is 10/6
    // within 3 %.
    let ratio = rpm_end / rpm_start;
    assert!(
        (ratio / (10.0 / 6.0) - 1.0).abs() < 0.03,
        "rpm ratio {ratio}"
    );
}

#[test]
fn two_runs_give_identical_events_and_reused_storage_starts_afresh() {
    // 3 s: the first releases (from ~1.9 s) during a 1 s ramp. The second run reuses the same
    // (now dirty) storage: a world starts from its counters, not from what the buffers held.
    let mut storage = Box::new(MeterStorage::new());
    let run = |storage: &mut MeterStorage| {
        let mut sim = ControllerSim::new(storage, params(), 3).unwrap();
        drive(&mut sim, 1.5, 1.0, 3.0);
        let r = sim.rig();
        let rel: Vec<[u64; 2]> = r
            .releases()
            .iter()
            .map(|e| [e.time_s.to_bits(), e.travel_m.to_bits()])
            .collect();
        (rel, r.disc_rpm().to_bits(), sim.world().time().to_bits())
    };
    let a = run(&mut storage);
    let b = run(&mut storage);
    assert!(!a.0.is_empty(), "no release to compare");
    assert_eq!(a, b);
    eprintln!("{} releases bit-identical", a.0.len());
}

#[test]
fn more_seeds_than_the_storage_holds_is_a_capacity_error() {
    let mut storage = Box::new(MeterStorage::new());
    let p = SeedMeterParams {
        seeds: chufa_seed_meter_controller::SEEDS + 1,
        ..params()
    };
    match ControllerSim::new(&mut storage, p, 1) {
        Err(chufa_core::Error::Capacity { what, capacity }) => {
            assert_eq!(
                (what, capacity),
                ("bodies", chufa_seed_meter_controller::SEEDS)
            );
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("61 seeds accepted in storage for 60"),
    }
}
