//! Prints the action bit patterns of a policy file for observations read from stdin (hex lines),
//! in the format of `tests/data/golden_actions.txt`, with the kernel named by the second argument
//! (`scalar`, `avx`, `avx512`; `packed-` before it: the policy packed by columns,
//! `Policy::pack`). Built by `tests/target_cpu.rs` for two CPUs.

use std::io::Read;

use policy_runtime::Kernel;

fn main() {
    let usage = "usage: bits_probe <policy file> [packed-]scalar|avx|avx512 < observations";
    let path = std::env::args().nth(1).expect(usage);
    let arg = std::env::args().nth(2).expect(usage);
    let (packed, name) = match arg.strip_prefix("packed-") {
        Some(name) => (true, name.to_string()),
        None => (false, arg),
    };
    let kernel = Kernel::available()
        .find(|kernel| kernel.name() == name)
        .unwrap_or_else(|| panic!("kernel {name:?} is not available on this CPU"));
    let bytes = std::fs::read(&path).expect("read the policy file");
    let policy = policy_runtime::Policy::parse(&bytes).expect("a valid policy file");
    let mut buffer = vec![0.0f32; policy.packed_len()];
    let columns = policy.pack(&mut buffer).expect("a buffer of packed_len floats");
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
        match packed {
            true => columns.act_with(kernel, &observation, &mut action),
            false => policy.act_with(kernel, &observation, &mut action),
        }
        .expect("act");
        let words: Vec<String> = action
            .iter()
            .map(|a| format!("{:08x}", a.to_bits()))
            .collect();
        println!("{}", words.join(" "));
    }
}
