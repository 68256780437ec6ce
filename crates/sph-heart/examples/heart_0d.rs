//! Eight beats of the 0-D + cable heart: the per-beat table (HR, volumes,
//! EF, pressures, durations), then the activation map of the last beat.
//!
//! Run: `cargo run --release -p sph-heart --example heart_0d`

use sph_heart::{HeartModel, HeartParameters};

fn main() -> Result<(), sph_heart::HeartError> {
    let start = std::time::Instant::now();
    let mut heart = HeartModel::new(HeartParameters::default())?;
    heart.run_beats(8);
    println!("{}", heart.beats_csv());
    println!("{}", heart.activation_map_csv());
    println!(
        "8 beats ({:.1} s simulated, {} nodes) in {:.3} s wall time",
        heart.time(),
        heart.electro().node_count(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
