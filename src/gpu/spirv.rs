//! A minimal SPIR-V reader: struct member offsets, vertex inputs (Location and type) and
//! descriptor resources (DescriptorSet, Binding and kind), so tests can check that the Rust
//! tables in `layout` agree with what glslang compiled.

use std::collections::HashMap;

use ash::vk;

use crate::layout::ScalarKind;

const MAGIC: u32 = 0x0723_0203;
/// OpTypeImage's Dim operand for a texel buffer.
const DIM_BUFFER: u32 = 5;

mod op {
    pub const NAME: u32 = 5;
    pub const MEMBER_NAME: u32 = 6;
    pub const TYPE_INT: u32 = 21;
    pub const TYPE_FLOAT: u32 = 22;
    pub const TYPE_VECTOR: u32 = 23;
    pub const TYPE_IMAGE: u32 = 25;
    pub const TYPE_SAMPLER: u32 = 26;
    pub const TYPE_SAMPLED_IMAGE: u32 = 27;
    pub const TYPE_ARRAY: u32 = 28;
    pub const TYPE_RUNTIME_ARRAY: u32 = 29;
    pub const TYPE_STRUCT: u32 = 30;
    pub const TYPE_POINTER: u32 = 32;
    pub const VARIABLE: u32 = 59;
    pub const DECORATE: u32 = 71;
    pub const SPEC_CONSTANT_TRUE: u32 = 48;
    pub const SPEC_CONSTANT_FALSE: u32 = 49;
    pub const SPEC_CONSTANT: u32 = 50;
    pub const MEMBER_DECORATE: u32 = 72;
}

mod decoration {
    pub const BLOCK: u32 = 2;
    pub const BUFFER_BLOCK: u32 = 3;
    pub const BUILT_IN: u32 = 11;
    pub const LOCATION: u32 = 30;
    pub const BINDING: u32 = 33;
    pub const DESCRIPTOR_SET: u32 = 34;
    pub const OFFSET: u32 = 35;
    pub const SPEC_ID: u32 = 1;
}

mod storage {
    pub const UNIFORM_CONSTANT: u32 = 0;
    pub const INPUT: u32 = 1;
    pub const UNIFORM: u32 = 2;
    pub const STORAGE_BUFFER: u32 = 12;
}

#[derive(Clone, Debug)]
enum Type {
    Scalar(ScalarKind),
    Vector(u32, u32),
    Struct,
    Pointer(u32),
    /// `storage`: the image's Sampled operand is 2 (read/written without a sampler);
    /// `buffer`: its Dim is Buffer (a texel buffer).
    Image {
        storage: bool,
        buffer: bool,
    },
    Sampler,
    /// The image type it samples.
    SampledImage(u32),
    Array(u32),
    Other,
}

/// A descriptor the shader declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resource {
    pub set: u32,
    pub binding: u32,
    pub ty: vk::DescriptorType,
}

/// A vertex (or fragment) input with a Location.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Input {
    pub location: u32,
    pub components: u32,
    pub kind: ScalarKind,
}

pub struct Module {
    names: HashMap<u32, String>,
    member_names: HashMap<(u32, u32), String>,
    decorations: HashMap<u32, Vec<(u32, u32)>>,
    member_offsets: HashMap<(u32, u32), u32>,
    types: HashMap<u32, Type>,
    variables: Vec<(u32, u32, u32)>,
    /// Specialisation constants: (result id, result type, opcode).
    spec_constants: Vec<(u32, u32, u32)>,
}

fn string_at(words: &[u32]) -> String {
    let bytes: Vec<u8> = words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .take_while(|&b| b != 0)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The module's words (little-endian), None unless it is SPIR-V (whole words, the magic
/// number, a complete header).
fn words(spirv: &[u8]) -> Option<Vec<u32>> {
    if !spirv.len().is_multiple_of(4) {
        return None;
    }
    let w: Vec<u32> = spirv
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (w.len() >= 5 && w[0] == MAGIC).then_some(w)
}

impl Module {
    /// Parses the instructions this reader needs; None for anything that is not SPIR-V.
    pub fn parse(spirv: &[u8]) -> Option<Self> {
        let w = words(spirv)?;
        let mut m = Module {
            names: HashMap::new(),
            member_names: HashMap::new(),
            decorations: HashMap::new(),
            member_offsets: HashMap::new(),
            types: HashMap::new(),
            variables: Vec::new(),
            spec_constants: Vec::new(),
        };
        let mut i = 5;
        while i < w.len() {
            let count = (w[i] >> 16) as usize;
            if count == 0 || i + count > w.len() {
                return None;
            }
            let ins = &w[i..i + count];
            let arg = |k: usize| ins.get(k).copied().unwrap_or(0);
            match w[i] & 0xffff {
                op::NAME => {
                    m.names.insert(arg(1), string_at(&ins[2..]));
                }
                op::MEMBER_NAME => {
                    m.member_names
                        .insert((arg(1), arg(2)), string_at(&ins[3..]));
                }
                op::DECORATE => m
                    .decorations
                    .entry(arg(1))
                    .or_default()
                    .push((arg(2), arg(3))),
                op::MEMBER_DECORATE if arg(3) == decoration::OFFSET => {
                    m.member_offsets.insert((arg(1), arg(2)), arg(4));
                }
                op::TYPE_INT => {
                    let kind = if arg(3) == 1 {
                        ScalarKind::Int
                    } else {
                        ScalarKind::Uint
                    };
                    m.types.insert(arg(1), Type::Scalar(kind));
                }
                op::TYPE_FLOAT => {
                    m.types.insert(arg(1), Type::Scalar(ScalarKind::Float));
                }
                op::TYPE_VECTOR => {
                    m.types.insert(arg(1), Type::Vector(arg(2), arg(3)));
                }
                op::TYPE_IMAGE => {
                    // OpTypeImage: result, sampled type, dim, depth, arrayed, MS, Sampled.
                    m.types.insert(
                        arg(1),
                        Type::Image {
                            storage: arg(7) == 2,
                            buffer: arg(3) == DIM_BUFFER,
                        },
                    );
                }
                op::TYPE_SAMPLER => {
                    m.types.insert(arg(1), Type::Sampler);
                }
                op::TYPE_SAMPLED_IMAGE => {
                    m.types.insert(arg(1), Type::SampledImage(arg(2)));
                }
                op::TYPE_ARRAY | op::TYPE_RUNTIME_ARRAY => {
                    m.types.insert(arg(1), Type::Array(arg(2)));
                }
                op::TYPE_STRUCT => {
                    m.types.insert(arg(1), Type::Struct);
                }
                op::TYPE_POINTER => {
                    m.types.insert(arg(1), Type::Pointer(arg(3)));
                }
                op::VARIABLE => m.variables.push((arg(2), arg(1), arg(3))),
                op::SPEC_CONSTANT_TRUE | op::SPEC_CONSTANT_FALSE | op::SPEC_CONSTANT => {
                    m.spec_constants.push((arg(2), arg(1), w[i] & 0xffff))
                }
                _ => {
                    if (21..=39).contains(&(w[i] & 0xffff)) {
                        m.types.entry(arg(1)).or_insert(Type::Other);
                    }
                }
            }
            i += count;
        }
        Some(m)
    }

    fn decoration(&self, id: u32, d: u32) -> Option<u32> {
        self.decorations
            .get(&id)?
            .iter()
            .find(|(k, _)| *k == d)
            .map(|(_, v)| *v)
    }

    fn has_decoration(&self, id: u32, d: u32) -> bool {
        self.decorations
            .get(&id)
            .is_some_and(|v| v.iter().any(|(k, _)| *k == d))
    }

    /// The specialisation constants the module declares: (SpecId, scalar type), sorted by
    /// SpecId. A constant without a SpecId (none glslang emits) is left out.
    pub fn spec_constants(&self) -> Vec<(u32, crate::layout::spec::SpecKind)> {
        use crate::layout::spec::SpecKind;
        let mut out: Vec<_> = self
            .spec_constants
            .iter()
            .filter_map(|&(id, ty, opcode)| {
                let spec_id = self.decoration(id, decoration::SPEC_ID)?;
                let kind = match (opcode, self.types.get(&ty)) {
                    (op::SPEC_CONSTANT_TRUE | op::SPEC_CONSTANT_FALSE, _) => SpecKind::Bool,
                    (_, Some(Type::Scalar(ScalarKind::Float))) => SpecKind::Float,
                    _ => SpecKind::Int,
                };
                Some((spec_id, kind))
            })
            .collect();
        out.sort_by_key(|(id, _)| *id);
        out
    }

    /// Member name → byte offset of the struct type named `name` (None when absent). A
    /// shader that copies a block member into a local variable has a second, undecorated
    /// struct of the same name; the decorated one is taken.
    pub fn struct_offsets(&self, name: &str) -> Option<HashMap<String, u32>> {
        let ids: Vec<u32> = self
            .names
            .iter()
            .filter(|(id, n)| {
                n.as_str() == name && matches!(self.types.get(id), Some(Type::Struct))
            })
            .map(|(id, _)| *id)
            .collect();
        if ids.is_empty() {
            return None;
        }
        let offsets_of = |id: u32| -> HashMap<String, u32> {
            self.member_names
                .iter()
                .filter(|((t, _), _)| *t == id)
                .filter_map(|((t, m), n)| {
                    self.member_offsets.get(&(*t, *m)).map(|&o| (n.clone(), o))
                })
                .collect()
        };
        Some(
            ids.into_iter()
                .map(offsets_of)
                .max_by_key(|m| m.len())
                .unwrap_or_default(),
        )
    }

    fn shape(&self, ty: u32) -> Option<(u32, ScalarKind)> {
        match self.types.get(&ty)? {
            Type::Scalar(k) => Some((1, *k)),
            Type::Vector(c, n) => match self.types.get(c)? {
                Type::Scalar(k) => Some((*n, *k)),
                _ => None,
            },
            _ => None,
        }
    }

    /// Input variables with a Location (built-ins excluded), sorted by location.
    pub fn inputs(&self) -> Vec<Input> {
        let mut out: Vec<Input> = self
            .variables
            .iter()
            .filter(|(_, _, sc)| *sc == storage::INPUT)
            .filter(|(id, _, _)| !self.has_decoration(*id, decoration::BUILT_IN))
            .filter_map(|&(id, ptr, _)| {
                let location = self.decoration(id, decoration::LOCATION)?;
                let Type::Pointer(pointee) = self.types.get(&ptr)? else {
                    return None;
                };
                let (components, kind) = self.shape(*pointee)?;
                Some(Input {
                    location,
                    components,
                    kind,
                })
            })
            .collect();
        out.sort_by_key(|i| i.location);
        out
    }

    /// Descriptor resources (set, binding, Vulkan descriptor type), sorted.
    pub fn resources(&self) -> Vec<Resource> {
        let mut out: Vec<Resource> = self
            .variables
            .iter()
            .filter_map(|&(id, ptr, sc)| {
                let set = self.decoration(id, decoration::DESCRIPTOR_SET)?;
                let binding = self.decoration(id, decoration::BINDING)?;
                let Type::Pointer(mut pointee) = self.types.get(&ptr)?.clone() else {
                    return None;
                };
                while let Some(Type::Array(e)) = self.types.get(&pointee) {
                    pointee = *e;
                }
                let ty = match (sc, self.types.get(&pointee)?) {
                    (storage::UNIFORM_CONSTANT, Type::SampledImage(image)) => {
                        match self.types.get(image) {
                            Some(Type::Image { buffer: true, .. }) => {
                                vk::DescriptorType::UNIFORM_TEXEL_BUFFER
                            }
                            _ => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                        }
                    }
                    (storage::UNIFORM_CONSTANT, &Type::Image { storage, buffer }) => {
                        match (storage, buffer) {
                            (true, true) => vk::DescriptorType::STORAGE_TEXEL_BUFFER,
                            (true, false) => vk::DescriptorType::STORAGE_IMAGE,
                            (false, true) => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
                            (false, false) => vk::DescriptorType::SAMPLED_IMAGE,
                        }
                    }
                    (storage::UNIFORM_CONSTANT, Type::Sampler) => vk::DescriptorType::SAMPLER,
                    (storage::STORAGE_BUFFER, Type::Struct) => vk::DescriptorType::STORAGE_BUFFER,
                    (storage::UNIFORM, Type::Struct)
                        if self.has_decoration(pointee, decoration::BUFFER_BLOCK) =>
                    {
                        vk::DescriptorType::STORAGE_BUFFER
                    }
                    (storage::UNIFORM, Type::Struct)
                        if self.has_decoration(pointee, decoration::BLOCK) =>
                    {
                        vk::DescriptorType::UNIFORM_BUFFER
                    }
                    _ => return None,
                };
                Some(Resource { set, binding, ty })
            })
            .collect();
        out.sort_by_key(|r| (r.set, r.binding));
        out
    }
}

/// Member name → byte offset for the struct type named `struct_name` (None when the module
/// has no such struct or is not SPIR-V).
pub fn member_offsets(spirv: &[u8], struct_name: &str) -> Option<HashMap<String, u32>> {
    Module::parse(spirv)?.struct_offsets(struct_name)
}

/// SPIR-V execution modes the driver-debugging switches add or remove.
pub mod execution_mode {
    pub const EARLY_FRAGMENT_TESTS: u32 = 9;
    pub const DEPTH_GREATER: u32 = 14;
    pub const DEPTH_LESS: u32 = 15;
    pub const DEPTH_UNCHANGED: u32 = 16;
}

const OP_EXECUTION_MODE: u32 = 16;

/// `spirv` with the OpExecutionMode instructions of the modes in `remove` taken out and one
/// OpExecutionMode per mode in `add` (not already present) put next to the first existing one,
/// for the same entry point. None for anything that is not SPIR-V or has no execution mode.
/// The instructions have no result ids, so nothing else in the module changes.
pub fn patch_execution_modes(spirv: &[u8], remove: &[u32], add: &[u32]) -> Option<Vec<u8>> {
    let w = words(spirv)?;
    let mut out: Vec<u32> = w[..5].to_vec();
    let mut present = Vec::new();
    let mut first = None;
    let mut i = 5;
    while i < w.len() {
        let count = (w[i] >> 16) as usize;
        if count == 0 || i + count > w.len() {
            return None;
        }
        let ins = &w[i..i + count];
        if ins[0] & 0xffff == OP_EXECUTION_MODE && count >= 3 {
            first.get_or_insert((out.len(), ins[1]));
            present.push(ins[2]);
            if remove.contains(&ins[2]) {
                i += count;
                continue;
            }
        }
        out.extend_from_slice(ins);
        i += count;
    }
    let (at, entry) = first?;
    let inserted: Vec<u32> = add
        .iter()
        .filter(|m| !present.contains(m))
        .flat_map(|&m| [(3 << 16) | OP_EXECUTION_MODE, entry, m])
        .collect();
    out.splice(at..at, inserted);
    Some(out.iter().flat_map(|x| x.to_le_bytes()).collect())
}

/// The execution modes `spirv` declares (any entry point).
pub fn execution_modes(spirv: &[u8]) -> Vec<u32> {
    let w = words(spirv).unwrap_or_default();
    let mut modes = Vec::new();
    let mut i = 5;
    while i < w.len() {
        let count = (w[i] >> 16) as usize;
        if count == 0 || i + count > w.len() {
            break;
        }
        if w[i] & 0xffff == OP_EXECUTION_MODE && count >= 3 {
            modes.push(w[i + 2]);
        }
        i += count;
    }
    modes
}

#[cfg(test)]
mod patch_tests {
    use super::*;

    #[test]
    fn execution_modes_are_removed_and_added_on_the_ray_cast() {
        let fs = crate::gpu::shaders::TETRA_FRAG;
        let before = execution_modes(fs);
        assert!(before.contains(&execution_mode::DEPTH_LESS));
        assert!(!before.contains(&execution_mode::EARLY_FRAGMENT_TESTS));
        let p = patch_execution_modes(
            fs,
            &[execution_mode::DEPTH_LESS],
            &[execution_mode::EARLY_FRAGMENT_TESTS],
        )
        .unwrap();
        let after = execution_modes(&p);
        assert!(!after.contains(&execution_mode::DEPTH_LESS));
        assert!(after.contains(&execution_mode::EARLY_FRAGMENT_TESTS));
        // Everything else is untouched: one 3-word instruction out, one in.
        assert_eq!(p.len(), fs.len());
        assert_eq!(before.len(), after.len());
        assert!(patch_execution_modes(b"not spir-v", &[], &[]).is_none());
    }
}
