//! Calls one piece of the core N times, for instruction counts under callgrind (a development
//! probe; docs/benchmarks.md "Where the time goes"):
//!
//!   valgrind --tool=callgrind target/release/examples/cost_probe forward_flight 100000
//!
//! Per call = (total − total at N = 0) / N. Pieces: forward_flight, forward_standing,
//! prepare, semi_implicit_step, walk_tick.
use harpy_rs::control::ControllerConfig;
use harpy_rs::pose::{URDF_ZERO_KNEE, standing_state};
use harpy_rs::sim::ClosedLoop;
use harpy_rs::{Inputs, Method, Model, Params, State, Stepper, Terrain};
use nalgebra::Vector3;
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let piece = args.first().map(String::as_str).unwrap_or("forward_flight");
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let model = Model::new(Params::harpy(), Terrain::default()).unwrap();
    let u = Inputs { joint: [0.3, -0.3, 1.0, 1.0, 0.5, -0.5], thrust: [Vector3::new(0.0, 0.5, 7.0), Vector3::new(0.0, -0.5, 7.0)] };
    let p = &model.params;
    let sink = p.total_mass() * p.g / (2.0 * p.k_gp);
    let mut stand = standing_state(&model, URDF_ZERO_KNEE, -sink).unwrap();
    stand.pd = Vector3::new(0.003, -0.001, -0.002);
    let mut flight = State::at_rest(Vector3::new(0.1, -0.2, 2.5));
    flight.r = harpy_rs::so3::exp(&Vector3::new(0.3, -1.1, 0.7));
    flight.q = [0.2, -0.3, 0.5, -0.4, 0.6, -0.7];
    flight.qd = [1.0, -2.0, 0.5, 1.5, -0.8, 2.2];
    flight.w = Vector3::new(1.2, -0.4, 2.0);
    flight.pd = Vector3::new(0.5, 1.0, -1.5);
    match piece {
        "forward_flight" => (0..n).for_each(|_| {
            black_box(model.forward(black_box(&flight), &u, None, &[]).unwrap());
        }),
        "forward_standing" => (0..n).for_each(|_| {
            black_box(model.forward(black_box(&stand), &u, None, &[]).unwrap());
        }),
        "prepare" => (0..n).for_each(|_| {
            black_box(model.prepare(black_box(&flight)).unwrap());
        }),
        "semi_implicit_step" => {
            let st = Stepper::new(Method::SemiImplicit, 1e-3).unwrap();
            (0..n).for_each(|_| {
                black_box(st.step(&model, black_box(&stand), &u, &[]).unwrap());
            })
        }
        "walk_tick" => {
            let x0 = standing_state(&model, URDF_ZERO_KNEE, 0.02).unwrap();
            let mut lp = ClosedLoop::new(&model, &x0, &ControllerConfig::default(), 1e-3, Method::SemiImplicit).unwrap();
            for _ in 0..3000 {
                lp.tick(&[], &mut |_, _| {}).unwrap();
            }
            (0..n).for_each(|_| {
                black_box(lp.tick(&[], &mut |_, _| {}).unwrap());
            })
        }
        other => panic!("unknown piece {other}"),
    }
}
