//! `grasp`: train, evaluate and run the grasp detector from the command line.
fn main() {
    println!("grasp {}", env!("CARGO_PKG_VERSION"));
}
