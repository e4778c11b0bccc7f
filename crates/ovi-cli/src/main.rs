//! `ovi`: the command-line front end. Parses flags, calls the library crates, prints.
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "ovi",
    version,
    about = "Value-based imitation learning (OVI and friends)"
)]
enum Cli {}

fn main() -> anyhow::Result<()> {
    let _cli = Cli::parse();
    Ok(())
}
