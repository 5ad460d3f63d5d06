//! The settled-box start state equals LAMMPS' `init.data` from `gen_lattice.py` bit for bit.

use chufa_rigs::{SettledBox, SplitMix64};

#[test]
fn lattice_matches_gen_lattice_py_bit_for_bit() {
    // Atoms 1, 4998, 9998 and 9999 of init.data written by shared/peer/lammps/gen_lattice.py
    // (Python repr, i.e. shortest round-trip decimal: equal strings mean equal bits).
    let expected: [(usize, [f64; 3]); 4] = [
        (
            1,
            [
                0.007669848873278187,
                0.007891824892327521,
                0.0048000000000000004,
            ],
        ),
        (
            4998,
            [
                0.03422685335203345,
                0.06897410545493245,
                0.09280000000000001,
            ],
        ),
        (
            9998,
            [
                0.08694663987045792,
                0.13077372370605228,
                0.18080000000000002,
            ],
        ),
        (
            9999,
            [0.0954050148849831, 0.131014490693315, 0.18080000000000002],
        ),
    ];
    let mut rng = SplitMix64::new(20250722);
    let sites: Vec<_> = (0..10_000).map(|n| SettledBox::site(n, &mut rng)).collect();
    for (id, xyz) in expected {
        let p = sites[id - 1].to_array();
        assert_eq!(
            p.map(f64::to_bits),
            xyz.map(f64::to_bits),
            "atom {id}: {p:?}"
        );
    }
}
