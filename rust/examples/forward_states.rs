//! `Model::forward` on given states, timed: the Rust side of `benches/compare.py`'s
//! forward-dynamics row, run on the same states as Pinocchio's C++ (benches/native/).
//!
//!   forward_states IN.bin OUT.bin N REPEATS
//!
//! IN.bin (float64): N rows of a state (30) and u_joint (6), default parameters, no thrust,
//! flat ground. OUT.bin: N rows of the accelerations (12). Prints the best per-state time over
//! REPEATS passes through the N states: "forward <µs>".
use harpy_rs::{Inputs, Model, Params, State, Terrain};
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output, n, repeats] = args.as_slice() else {
        eprintln!("usage: forward_states IN.bin OUT.bin N REPEATS");
        std::process::exit(2);
    };
    let n: usize = n.parse().expect("N");
    let repeats: usize = repeats.parse().expect("REPEATS");
    let bytes = std::fs::read(input).expect("read IN.bin");
    let vals: Vec<f64> = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
    assert_eq!(vals.len(), n * 36, "IN.bin holds N rows of 36 numbers");
    let model = Model::new(Params::harpy(), Terrain::default()).expect("model");
    let mut xs = Vec::with_capacity(n);
    let mut us = Vec::with_capacity(n);
    for row in vals.chunks_exact(36) {
        xs.push(State::from_slice("x", &row[..30]).expect("valid state"));
        let mut joint = [0.0; 6];
        joint.copy_from_slice(&row[30..]);
        us.push(Inputs { joint, ..Default::default() });
    }
    let mut acc = vec![[0.0; 12]; n];
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t0 = Instant::now();
        for i in 0..n {
            let r = model.forward(black_box(&xs[i]), &us[i], None, &[]).expect("forward");
            acc[i].copy_from_slice(r.accel.as_slice());
        }
        best = best.min(t0.elapsed().as_secs_f64() / n as f64);
        black_box(&acc);
    }
    let out: Vec<u8> = acc.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(output, out).expect("write OUT.bin");
    println!("forward {:.6}", best * 1e6);
}
