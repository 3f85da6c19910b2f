//! Prints the action bit patterns of a policy file for observations read from stdin (hex lines),
//! in the format of `tests/data/golden_actions.txt`. Built by `tests/target_cpu.rs` for two CPUs.

use std::io::Read;

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: bits_probe <policy file> < observations");
    let bytes = std::fs::read(&path).expect("read the policy file");
    let policy = policy_runtime::Policy::parse(&bytes).expect("a valid policy file");
    let mut input = String::new();
    std::io::stdin()
        .read_to_string(&mut input)
        .expect("read stdin");
    let mut action = vec![0.0f32; policy.action_size()];
    for line in input.lines() {
        let observation: Vec<f32> = line
            .split_whitespace()
            .map(|word| f32::from_bits(u32::from_str_radix(word, 16).expect("hex bit pattern")))
            .collect();
        policy.act(&observation, &mut action).expect("act");
        let words: Vec<String> = action
            .iter()
            .map(|a| format!("{:08x}", a.to_bits()))
            .collect();
        println!("{}", words.join(" "));
    }
}
