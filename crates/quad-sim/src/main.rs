//! The `quad-sim` binary; everything lives in [`quad_sim::cli`].

fn main() {
    std::process::exit(quad_sim::cli::main(std::env::args_os()));
}
