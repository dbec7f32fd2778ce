//! The `lipjaw` command line.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let code = match args.get(1).map(|s| s.as_str()) {
        Some("bench-cube") => lipjaw::fem::bench_cube::cli(&args[2..]),
        _ => {
            eprintln!("usage: lipjaw <command> [args]\ncommands: bench-cube");
            2
        }
    };
    std::process::exit(code);
}
