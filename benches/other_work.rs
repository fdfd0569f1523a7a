// Shared by benches/mpc_step.rs and benches/ab/main.rs (`include!`d: the A/B crate is built
// outside the workspace).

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
