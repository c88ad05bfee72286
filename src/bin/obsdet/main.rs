//! The obsdet command line: detect, compare, bench, demo, info, eval.
mod args;
mod bags;
mod bench;
mod compare;
mod demo;
mod detect;
mod eval;
mod info;
mod legend;
mod outputs;
mod paths;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "obsdet",
    version,
    about = "Obstacle detection on range images (Talukder 2002; Mendes, Osório & Wolf 2015)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Detect(Box<detect::DetectArgs>),
    Compare(compare::CompareArgs),
    Bench(bench::BenchArgs),
    Demo(demo::DemoArgs),
    Info(info::InfoArgs),
    Eval(eval::EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(a) => detect::run(*a),
        Command::Compare(a) => compare::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Info(a) => info::run(a),
        Command::Eval(a) => eval::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("obsdet: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The backend named on the command line, or the definition itself
/// (cpu-full), which also takes the level frame.
fn backend(named: Option<args::BackendArg>) -> obsdet::Backend {
    named.map_or(obsdet::Backend::CpuFull, |b| b.0)
}
