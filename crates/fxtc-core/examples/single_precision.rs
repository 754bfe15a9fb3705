//! Example A, 20 s with the incipient fault, in `f64` and in `f32`, both modes: the figures
//! of `docs/law.md` §14 side by side, and the size of one controller in each precision.
//!
//! ```text
//! cargo run --release -p fxtc-core --example single_precision [-- --final]
//! ```
//!
//! With `--final` it prints only the final `|z1|` of the `f32` run of each mode (one line
//! `paper <value>`, one `compensated <value>`), the reference the firmware example is checked
//! against (`scripts/firmware.sh` runs this example without the `std` feature, so the
//! controller uses the same `libm` routines as the target).

#[path = "shared/example_a_loop.rs"]
mod example_a_loop;

use example_a_loop::{plain_step, run, Figures, PlantMath};
use fxtc_core::{presets, Mode};

fn figures<T: PlantMath>(mode: Mode) -> Result<Figures, Box<dyn std::error::Error>> {
    run::<T>(mode, 20.0, plain_step).map_err(|e| format!("{e:?}").into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let modes = [Mode::Paper, Mode::Compensated];
    if std::env::args().any(|a| a == "--final") {
        for mode in modes {
            println!("{} {:.12}", mode.name(), figures::<f32>(mode)?.final_abs_z1);
        }
        return Ok(());
    }
    for mode in modes {
        let (a, b) = (figures::<f64>(mode)?, figures::<f32>(mode)?);
        println!("mode = {}", mode.name());
        let tc = |f: &Figures| f.t_c.map_or("never".to_owned(), |t| format!("{t:.3}"));
        println!("  {:<24} {:>14} {:>14}", "", "f64", "f32");
        println!("  {:<24} {:>14} {:>14}", "steps", a.steps, b.steps);
        println!("  {:<24} {:>14} {:>14}", "t_c(0.05) [s]", tc(&a), tc(&b));
        for (name, x, y) in [
            (
                "max|z1| 1 s..T0",
                a.max_abs_z1_1s_to_fault,
                b.max_abs_z1_1s_to_fault,
            ),
            (
                "max|z1| after T0",
                a.max_abs_z1_after_fault,
                b.max_abs_z1_after_fault,
            ),
            ("final |z1|", a.final_abs_z1, b.final_abs_z1),
            ("u_min", a.u_min, b.u_min),
            ("u_max", a.u_max, b.u_max),
        ] {
            println!(
                "  {name:<24} {x:>14.6e} {y:>14.6e}  ({:+.3} %)",
                100.0 * (y - x) / x
            );
        }
    }
    println!(
        "size_of Controller: Example A f64 {} B, f32 {} B; electromechanical f64 {} B, f32 {} B",
        core::mem::size_of::<presets::ExampleA<f64>>(),
        core::mem::size_of::<presets::ExampleA<f32>>(),
        core::mem::size_of::<presets::Electromechanical<f64>>(),
        core::mem::size_of::<presets::Electromechanical<f32>>(),
    );
    Ok(())
}
