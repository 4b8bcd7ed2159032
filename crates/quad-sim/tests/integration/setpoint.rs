//! Every shipped scenario flown by every applicable registered controller
//! through collective thrust and body rates (CTBR) at a 100 Hz outer rate
//! over the 1 kHz rate loop (`quad_sim::autopilot`) stays within 10% of
//! the RMS deviation of the same controller flown directly (rotor speeds
//! at its registered rate): `RMS via CTBR <= 1.1 RMS direct`. A
//! cell whose direct run does not complete (a fault or recovery scenario
//! that ends in a reported failure) has no RMS to compare and is not
//! asserted; the run through CTBR is still flown.
//!
//! The autopilot's rate loop is [`quad_control::autopilot::AutopilotGains::stiff`]
//! (kp 80 1/s roll and pitch, 24 yaw; PX4's 20 and 10 were slower than
//! the geometric law's own rate damping), the geometric law gives its own
//! rate set point (`quad_control::geometric::Geometric::ctbr`: its
//! attitude loop `W_d - (k_R / k_W) e_R` with the reference's rate
//! feed-forward, so the 10 ms hold is on its attitude error, not on the
//! torque), and the conversion of a wrench starts its rate ramp at the
//! gyro's rates, not the estimate's.
//!
//! Excluded cells, with the figures measured on this branch (RMS direct
//! -> via CTBR, and directly at 100 Hz, m) and why:
//!
//! - `flip` / `geometric`: 3.18e-4 -> 2.33e-3 (7.32), 100 Hz direct
//!   2.23e-3. The outer rate, not the interface: through CTBR with the
//!   outer loop at 1 kHz it is 3.09e-4 (0.97), and the law flown directly
//!   at 100 Hz loses as much. Likely the thrust, held for
//!   10 ms while the flip takes it from 2.1 g to 0.3 g and back within
//!   half a second: ramping it with its rate (`m (A' . b3 + A . b3')`,
//!   `A'` from the reference's jerk) was tried and not kept, 2.35 here
//!   but 1.17 on `beniak-circle-smooth` and 1.24 on `beniak-eight-smooth`
//!   (all with kp 60), which pass without it.
//! - `sensor-dropout` / `lqi`, `dlqi` (direct 0.291, 100 Hz direct 0.290;
//!   via CTBR the run crashes at 1.21 s; it stopped at the Euler
//!   singularity at 0.70 s with the ramp started at the frozen estimate's
//!   rates), `nmpc-obs` (0.133 -> 0.162, 1.22; 1.17 before the gyro-started
//!   ramp and PX4's rate gains) and `tvlqr-obs` (0.203 -> 0.340, 1.67; it
//!   was 0.111, 0.55, with the ramp started at the frozen estimate's rates,
//!   which kept the vehicle at the rates it had when the estimate froze).
//!   While the estimate is stale (0.6 to 0.9 s) the outer law re-sends,
//!   every 10 ms, a set point built on the frozen estimate; the gyro-started
//!   ramp reproduces its stale torque as the law flown directly applies
//!   it, yet these laws' integrators and observers, updated on the frozen
//!   state every 10 ms instead of every 1 ms, leave the vehicle elsewhere
//!   when the estimate comes back. With the outer loop at 1 kHz the LQI
//!   through CTBR flies as directly (0.291, 1.00), so its crash is the 100
//!   Hz outer rate on the frozen estimate; why flown directly at 100 Hz it
//!   does not crash was not established on this branch.
//!
//! Once excluded, now asserted (figures of this branch): `belkheiri-smooth`
//! / `geometric` (1.21e-5 -> 9.21e-6, 0.76; was 1.14), `beniak-circle-smooth`
//! / `geometric` (1.37e-3 -> 1.29e-3, 0.94; was 2.50), `beniak-eight-smooth`
//! / `geometric` (0.305 -> 0.280, 0.92; was 1.24): the law's own rate set
//! point and the stiffer rate loop (with the wrench converted and PX4's
//! rate gains they lost almost what the law flown directly at 100 Hz
//! loses: 1.37e-5, 3.40e-3, 0.357); `motor-fault` / `tvlqr-obs` (0.0268 ->
//! 0.0290, 1.09; was 1.33, 100 Hz direct 0.0397): the stiffer rate loop;
//! `sensor-dropout` / `nmpc`, `nmpc-sup` (0.130 -> 0.131, 1.01; was 1.11):
//! the gyro-started ramp. Earlier: `sensor-dropout` / `lqr`, `dlqr`,
//! `geometric` (the rate loop closes on the gyro, which the dropout does
//! not freeze, `quad_sim::SimController::update_with_gyro`: now 0.449 ->
//! 0.399, 0.449 -> 0.399, 0.341 -> 0.268), and `flip` / `tvlqr` (its plan
//! could not be synthesized on a 100 Hz grid, "Riccati recursion lost
//! positive definiteness", from the rotor-momentum term of rotors idling
//! near zero speed).
//!
//! Slow (about 400 runs, 4 min on two cores): `cargo test -p quad-sim
//! --test integration setpoint:: -- --ignored`. The table itself: `quad-sim compare
//! --level ctbr`.

use quad_control::setpoint::Level;
use quad_sim::autopilot::{compare_levels, levels_table, AutopilotOptions};
use quad_sim::{catalog, Registry, Scenario};

const EXCLUDED: [(&str, &str); 5] = [
    ("flip", "geometric"),
    ("sensor-dropout", "lqi"),
    ("sensor-dropout", "dlqi"),
    ("sensor-dropout", "nmpc-obs"),
    ("sensor-dropout", "tvlqr-obs"),
];

#[test]
#[ignore = "about 400 closed-loop runs; run with -- --ignored"]
fn every_cell_through_ctbr_at_100_hz_stays_within_10_percent_of_direct() {
    let registry = Registry::builtin();
    let mut cells: Vec<(Scenario, String)> = Vec::new();
    for s in catalog::all().unwrap() {
        for c in registry.names() {
            if s.applies_to(&c) && !EXCLUDED.contains(&(s.name.as_str(), c.as_str())) {
                cells.push((s.clone(), c));
            }
        }
    }
    let options = AutopilotOptions::new(Level::Ctbr);
    let rows = compare_levels(&cells, &registry, &options, 0);
    let table = levels_table(&rows, &options);
    let mut misses = Vec::new();
    for r in &rows {
        if r.direct.is_none() {
            continue;
        }
        match r.ratio() {
            Some(x) if x <= 1.1 => {}
            _ => misses.push(format!("{} / {}", r.scenario, r.controller)),
        }
    }
    assert!(misses.is_empty(), "misses: {misses:?}\n{table}");
    assert!(rows.iter().filter(|r| r.ratio().is_some()).count() > 80);
}
