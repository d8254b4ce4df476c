//! `lmc`: the command-line program (placeholder).

fn main() {
    println!("lmc: nothing here yet");
}
