//! Prints the RAM that networks and agents of the minefield's shape take (`size_of`).
//!
//! `cargo run -p falcon-core --example sizes`

use core::mem::size_of;
use falcon_core::{Category, Falcon, RFalcon, TdFalcon};

macro_rules! row {
    ($cap:literal) => {
        println!(
            "{:>5} | {:>8} | {:>8} | {:>9} | {:>8}",
            $cap,
            $cap * size_of::<Category<f32, 18, 5>>(),
            size_of::<Falcon<f32, 18, 5, $cap>>(),
            size_of::<TdFalcon<f32, 18, 5, $cap>>(),
            size_of::<RFalcon<f32, 18, 5, $cap>>(),
        );
    };
}

fn main() {
    println!(
        "one category node (18 state, 5 action, f32): {} bytes",
        size_of::<Category<f32, 18, 5>>()
    );
    println!("  CAP | weights+ | Falcon   | TdFalcon  | RFalcon");
    row!(16);
    row!(64);
    row!(256);
    row!(1024);
}
