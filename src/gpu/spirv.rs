//! A minimal SPIR-V reader: struct member offsets by name, so tests can check that the Rust
//! mirror of a GLSL block has the layout glslang gave it.

use std::collections::HashMap;

const OP_NAME: u32 = 5;
const OP_MEMBER_NAME: u32 = 6;
const OP_MEMBER_DECORATE: u32 = 72;
const DECORATION_OFFSET: u32 = 35;

fn words(spirv: &[u8]) -> Vec<u32> {
    spirv
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn string_at(words: &[u32]) -> String {
    let bytes: Vec<u8> = words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .take_while(|&b| b != 0)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Member name → byte offset for the struct type named `struct_name`, or None if the module
/// has no such struct (or it was stripped of names).
pub fn member_offsets(spirv: &[u8], struct_name: &str) -> Option<HashMap<String, u32>> {
    let w = words(spirv);
    if w.len() < 5 || w[0] != 0x0723_0203 {
        return None;
    }
    let mut id = None;
    let mut names: HashMap<u32, String> = HashMap::new();
    let mut offsets: HashMap<u32, u32> = HashMap::new();
    let mut i = 5;
    // Two passes are not needed: names precede decorations in a valid module, but we collect
    // everything for every struct and filter at the end.
    let mut all_names: Vec<(u32, u32, String)> = Vec::new();
    let mut all_offsets: Vec<(u32, u32, u32)> = Vec::new();
    while i < w.len() {
        let count = (w[i] >> 16) as usize;
        let op = w[i] & 0xffff;
        if count == 0 || i + count > w.len() {
            return None;
        }
        let ins = &w[i..i + count];
        match op {
            OP_NAME if string_at(&ins[2..]) == struct_name => id = Some(ins[1]),
            OP_MEMBER_NAME => all_names.push((ins[1], ins[2], string_at(&ins[3..]))),
            OP_MEMBER_DECORATE if ins[3] == DECORATION_OFFSET => {
                all_offsets.push((ins[1], ins[2], ins[4]))
            }
            _ => {}
        }
        i += count;
    }
    let id = id?;
    for (t, m, n) in all_names {
        if t == id {
            names.insert(m, n);
        }
    }
    for (t, m, o) in all_offsets {
        if t == id {
            offsets.insert(m, o);
        }
    }
    Some(
        names
            .into_iter()
            .filter_map(|(m, n)| offsets.get(&m).map(|&o| (n, o)))
            .collect(),
    )
}
