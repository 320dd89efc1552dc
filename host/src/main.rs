fn main() {
    println!("robcal");
}
