//! Open-loop flight from a tilted hover: the Belkheiri airframe starts at
//! rest with 0.1 rad of roll and its trim rotor speeds held constant. The
//! tilted thrust vector pushes it sideways and, having lost part of its
//! vertical component, it sinks. Prints the state every 0.1 s.
//!
//! Run with `cargo run --release --example open_loop`.

use quad::model::{rk4_step, Disturbance, Params, State};

fn main() -> Result<(), quad::model::ModelError> {
    let params = Params::<f64>::belkheiri2012();
    let trim = params.hover()?;
    println!(
        "Belkheiri airframe, trim rotor speeds {:.2} {:.2} {:.2} {:.2} rad/s, roll 0.1 rad, open loop",
        trim[0], trim[1], trim[2], trim[3]
    );
    let mut x = State::default();
    x.euler[0] = 0.1;
    let dt = 1e-3;
    println!(
        "{:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8}",
        "t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw"
    );
    for step in 0..=2000 {
        if step % 100 == 0 {
            println!(
                "{:5.2} {:9.4} {:9.4} {:9.4} {:9.4} {:9.4} {:9.4} {:8.4} {:8.4} {:8.4}",
                step as f64 * dt,
                x.position.x,
                x.position.y,
                x.position.z,
                x.velocity.x,
                x.velocity.y,
                x.velocity.z,
                x.euler[0],
                x.euler[1],
                x.euler[2]
            );
        }
        x = rk4_step(&params, &x, &trim, &Disturbance::none(), dt)?;
    }
    Ok(())
}
