//! The `lipjaw` command line.
fn main() {
    eprintln!("lipjaw: commands are being built (bench-cube, reproduce, run)");
    std::process::exit(2);
}
