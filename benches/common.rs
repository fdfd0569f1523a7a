// Shared by benches/mpc_step.rs and tools/ab/main.rs (`include!`d: the A/B crate is built
// outside the workspace): the random operating points and the work between calls.

/// Work a controller's core does between two calls on an ECU: a pass over 8 MiB (evicts the
/// data caches, L2 and most of L3), and unrelated code — a sort, a hash map, formatting — that
/// takes over the instruction cache and the branch predictors.
struct OtherWork {
    memory: Vec<u8>,
    keys: Vec<u32>,
    map: std::collections::HashMap<u32, u64>,
    text: String,
}

impl OtherWork {
    fn new() -> Self {
        Self { memory: vec![0u8; 8 << 20], keys: (0..4096u32).map(|k| k.wrapping_mul(2_654_435_761)).collect(), map: Default::default(), text: String::new() }
    }

    fn run(&mut self, k: usize) {
        for line in self.memory.chunks_mut(64) {
            line[0] = line[0].wrapping_add(k as u8);
        }
        self.keys.rotate_left(k % 97 + 1);
        let mut sorted = self.keys.clone();
        sorted.sort_unstable();
        for &key in sorted.iter().step_by(16) {
            *self.map.entry(key ^ k as u32).or_default() += 1;
        }
        self.text.clear();
        for key in sorted.iter().take(64) {
            use std::fmt::Write;
            let _ = write!(self.text, "{key:08x},");
        }
        black_box((&self.memory, &self.map, &self.text));
        if self.map.len() > 100_000 {
            self.map.clear();
        }
    }
}

/// 10 000 independent random operating points (xorshift, fixed seed): u, v, r, φ, φ̇, δ and the
/// driver's four wheel torques, SI.
fn random_states() -> Vec<[f64; 10]> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut range = |lo: f64, hi: f64| lo + (hi - lo) * next();
    (0..10_000)
        .map(|_| {
            let (u, v, r, roll, rr, d) = (range(4.0, 40.0), range(-2.0, 2.0), range(-0.8, 0.8), range(-0.15, 0.15), range(-0.8, 0.8), range(-0.15, 0.15));
            [u, v, r, roll, rr, d, range(-900.0, 900.0), range(-900.0, 900.0), range(-900.0, 900.0), range(-900.0, 900.0)]
        })
        .collect()
}

/// The MpcInput of a state laid out as `random_states` (and the recorded traces' columns) for the
/// rollcore crate `$core` (the A/B has two of them).
macro_rules! mpc_input {
    ($core:ident, $p:expr) => {{
        let p = $p;
        $core::MpcInput {
            u: p[0],
            v: p[1],
            yaw_rate: p[2],
            roll: p[3],
            roll_rate: p[4],
            steer: p[5],
            driver_torque: [p[6], p[7], p[8], p[9]],
            brake_torque: [0.0; 4],
            lateral_accel: None,
            longitudinal_accel: None,
        }
    }};
}
