//! `host-sim`: see the library docs and `--help`.

fn main() {
    std::process::exit(host_sim::cli::main());
}
