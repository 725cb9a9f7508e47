//! What handing data from one core to another costs here. A step on two
//! threads forks and joins about a dozen times, and each pass reads what the
//! last one wrote, often on the other core; two separate one-thread runs hand
//! nothing over. Run with `cargo run --release` on an otherwise idle machine
//! with at least two cores; the two threads spin, so the OS keeps them apart.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering::*};
use std::time::Instant;

/// Steps of a ping-pong between two threads over one atomic.
const ROUND_TRIPS: u64 = 1_000_000;

fn main() {
    println!("cache-line round trip between two threads: {:.0} ns", round_trip_ns());
    for bytes in [256 << 10, 1 << 20, 4 << 20] {
        let (alone, shared) = write_after_read(bytes);
        println!(
            "writing {} KiB: {:.1} GB/s when only this core read it, {:.1} GB/s when the other core read it last",
            bytes >> 10,
            bytes as f64 / alone / 1e9,
            bytes as f64 / shared / 1e9,
        );
    }
}

/// One thread sets odd values, the other answers with the next even one.
fn round_trip_ns() -> f64 {
    let flag = Arc::new(AtomicU64::new(0));
    let other = flag.clone();
    let pong = std::thread::spawn(move || {
        for i in 0..ROUND_TRIPS {
            while other.load(Acquire) != 2 * i + 1 {}
            other.store(2 * i + 2, Release);
        }
    });
    let start = Instant::now();
    for i in 0..ROUND_TRIPS {
        flag.store(2 * i + 1, Release);
        while flag.load(Acquire) != 2 * i + 2 {}
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / ROUND_TRIPS as f64;
    pong.join().expect("the other thread ran");
    ns
}

/// The fastest time (s) of this thread writing `bytes`, after only it read
/// them and after the other thread read them, over several rounds.
fn write_after_read(bytes: usize) -> (f64, f64) {
    let words: Arc<Vec<AtomicU64>> = Arc::new((0..bytes as u64 / 8).map(AtomicU64::new).collect());
    let turn = Arc::new(AtomicU64::new(0));
    let (their_words, their_turn) = (words.clone(), turn.clone());
    const ROUNDS: u64 = 40;
    // Odd turns: the other thread reads every line, or does nothing on rounds kept for "alone".
    let reader = std::thread::spawn(move || {
        for round in 0..2 * ROUNDS {
            while their_turn.load(Acquire) != 2 * round + 1 {}
            if round % 2 == 1 {
                std::hint::black_box(read_lines(&their_words));
            }
            their_turn.store(2 * round + 2, Release);
        }
    });
    let (mut alone, mut shared) = (f64::MAX, f64::MAX);
    for round in 0..2 * ROUNDS {
        std::hint::black_box(read_lines(&words));
        turn.store(2 * round + 1, Release);
        while turn.load(Acquire) != 2 * round + 2 {}
        let start = Instant::now();
        for (k, word) in words.iter().enumerate() {
            word.store(k as u64 ^ round, Relaxed);
        }
        let took = start.elapsed().as_secs_f64();
        if round % 2 == 1 {
            shared = shared.min(took);
        } else {
            alone = alone.min(took);
        }
    }
    reader.join().expect("the other thread ran");
    (alone, shared)
}

/// One word of every cache line of `words`, summed.
fn read_lines(words: &[AtomicU64]) -> u64 {
    words
        .iter()
        .step_by(8)
        .map(|w| w.load(Relaxed))
        .fold(0, u64::wrapping_add)
}
