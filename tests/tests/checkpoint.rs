//! Checkpoints: a run stopped, written, read back and continued equals the uninterrupted run bit
//! for bit, with frictional histories open at the moment of the checkpoint.

use chufa::checkpoint::{self, Checkpoint, WorldState};
use chufa_contact::PaperModel;
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Wall, World};
use chufa_rigs::SplitMix64;
use chufa_tests::{one_material, storage, three_sphere_clump, world};

fn populate(w: &mut World<'_>) {
    let mut c = *w.config();
    c.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.set_config(c).unwrap();
    for k in 0..3 {
        let mut n = DVec3::ZERO;
        n[k] = 1.0;
        w.add_wall(Wall::plane(-n * 0.02, n, 0)).unwrap();
        w.add_wall(Wall::plane(n * 0.02, -n, 0)).unwrap();
    }
    let c = three_sphere_clump();
    let mut rng = SplitMix64::new(3);
    for i in 0..40 {
        let p = DVec3::new((i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64) * 0.009
            - DVec3::new(0.0135, 0.0135, 0.012);
        let mut d = BodyDesc::at_rest(c.view(), p);
        d.velocity = DVec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, 0.0);
        w.add_body(d, &c.spheres).unwrap();
    }
}

#[test]
fn resumed_run_is_bit_identical_with_open_frictional_contacts() {
    let model = PaperModel::default();
    let (n1, n2) = (30_000, 6000);
    let mut s = storage(40, 120);
    let mut straight = world(&mut s, one_material(0.45, 0.55, 0.05), 5e-6, 0.03);
    populate(&mut straight);
    for _ in 0..n1 + n2 {
        straight.step(&model, &mut ()).unwrap();
    }

    let mut s2 = storage(40, 120);
    let mut first = world(&mut s2, one_material(0.45, 0.55, 0.05), 5e-6, 0.03);
    populate(&mut first);
    for _ in 0..n1 {
        first.step(&model, &mut ()).unwrap();
    }
    let open = first
        .contact_histories()
        .filter(|(_, _, h)| h.tangential != DVec3::ZERO)
        .count();
    assert!(
        open > 10,
        "the checkpoint must hold frictional histories: {open}"
    );
    let ck = Checkpoint {
        chufa_version: "test".into(),
        run: (),
        world: WorldState::capture(&first),
        rig_state: vec![],
        files: (),
    };
    let path = std::env::temp_dir().join(format!("chufa-ck-{}.bin", std::process::id()));
    checkpoint::write(&path, &ck).unwrap();
    let back: Checkpoint<(), ()> = checkpoint::read(&path).unwrap();
    assert_eq!(back, ck);
    let mut s3 = back.world.storage();
    let mut resumed = back.world.restore(&mut s3, 0.0).unwrap();
    for _ in 0..n2 {
        resumed.step(&model, &mut ()).unwrap();
    }
    assert_eq!(resumed.bodies(), straight.bodies());
    assert_eq!(resumed.time().to_bits(), straight.time().to_bits());
    let _ = std::fs::remove_file(&path);
}

#[test]
fn damaged_checkpoints_are_refused_with_the_reason() {
    let mut s = storage(40, 120);
    let mut w = world(&mut s, one_material(0.45, 0.55, 0.05), 5e-6, 0.03);
    populate(&mut w);
    let ck = Checkpoint {
        chufa_version: "test".into(),
        run: 7u32,
        world: WorldState::capture(&w),
        rig_state: vec![1.0],
        files: (),
    };
    let path = std::env::temp_dir().join(format!("chufa-ck-bad-{}.bin", std::process::id()));
    checkpoint::write(&path, &ck).unwrap();
    let good = std::fs::read(&path).unwrap();
    let read = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        checkpoint::read::<u32, ()>(&path).unwrap_err().to_string()
    };
    let mut flipped = good.clone();
    let k = flipped.len() - 10;
    flipped[k] ^= 0x40;
    assert!(read(&flipped).contains("checksum"));
    assert!(read(&good[..good.len() / 2]).contains("truncated"));
    let mut version = good.clone();
    version[8] = 99;
    assert!(read(&version).contains("version 99"));
    assert!(read(b"hello, world, not a checkpoint").contains("not a chufa checkpoint"));
    let _ = std::fs::remove_file(&path);
}
