//! The `--no-terminate` driver switch, read from the SPIR-V of every fragment stage: it can
//! only do something if every fragment that writes nothing ends through END_FRAGMENT()
//! (glsl/include/end_fragment.glsl: `if (TERMINATE) { terminateInvocation; } else
//! { demote; }`), i.e. if every OpTerminateInvocation is reachable only through the true side
//! of a branch on the TERMINATE specialisation constant (`layout::spec::id::TERMINATE`, which
//! the switch sets to false) and the false side of that branch demotes (OpKill, or
//! OpDemoteToHelperInvocation: what `demote` compiles to). The image
//! test in tests/instruments.rs cannot see this: a switch that does nothing keeps the depth
//! too. No GPU needed.

use tetradisp::gpu::shaders;
use tetradisp::layout::spec;

/// A SPIR-V walker for END_FRAGMENT(): blocks, their branches, and where the terminations
/// and demotions lie relative to the branches on the TERMINATE constant. Only std: the
/// library's `gpu::spirv` reads declarations, not control flow.
mod end_fragment {
    use std::collections::{HashMap, HashSet};

    pub const MAGIC: u32 = 0x0723_0203;
    /// The SpecId decoration (OpDecorate target SpecId n).
    pub const DECORATION_SPEC_ID: u32 = 1;

    pub mod op {
        pub const NOP: u32 = 0;
        pub const SPEC_CONSTANT_TRUE: u32 = 48;
        pub const SPEC_CONSTANT_FALSE: u32 = 49;
        pub const SPEC_CONSTANT_OP: u32 = 52;
        pub const DECORATE: u32 = 71;
        pub const LOGICAL_NOT: u32 = 168;
        pub const LABEL: u32 = 248;
        pub const BRANCH: u32 = 249;
        pub const BRANCH_CONDITIONAL: u32 = 250;
        pub const SWITCH: u32 = 251;
        pub const KILL: u32 = 252;
        pub const RETURN: u32 = 253;
        pub const RETURN_VALUE: u32 = 254;
        pub const UNREACHABLE: u32 = 255;
        pub const TERMINATE_INVOCATION: u32 = 4416;
        pub const IGNORE_INTERSECTION_KHR: u32 = 4448;
        pub const TERMINATE_RAY_KHR: u32 = 4449;
        pub const EMIT_MESH_TASKS_EXT: u32 = 5294;
        pub const DEMOTE_TO_HELPER_INVOCATION: u32 = 5380;
    }

    /// Block terminators of SPIR-V 1.6 (the last instruction of every block).
    const TERMINATORS: &[u32] = &[
        op::BRANCH,
        op::BRANCH_CONDITIONAL,
        op::SWITCH,
        op::KILL,
        op::RETURN,
        op::RETURN_VALUE,
        op::UNREACHABLE,
        op::TERMINATE_INVOCATION,
        op::IGNORE_INTERSECTION_KHR,
        op::TERMINATE_RAY_KHR,
        op::EMIT_MESH_TASKS_EXT,
    ];

    /// The module's words (little-endian); an error unless it is SPIR-V.
    pub fn words(bytes: &[u8]) -> Result<Vec<u32>, String> {
        if !bytes.len().is_multiple_of(4) {
            return Err(format!("{} bytes: not whole words", bytes.len()));
        }
        let w: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if w.len() < 5 || w[0] != MAGIC {
            return Err("no SPIR-V header (magic number, 5 words)".into());
        }
        Ok(w)
    }

    /// One instruction: its first word's offset in the module, opcode and operand words.
    #[derive(Clone, Debug)]
    pub struct Instruction {
        pub at: usize,
        pub opcode: u32,
        pub operands: Vec<u32>,
    }

    impl Instruction {
        fn arg(&self, k: usize) -> u32 {
            self.operands.get(k).copied().unwrap_or(u32::MAX)
        }
    }

    /// The instructions after the 5-word header; each starts with (word count << 16) | opcode.
    pub fn instructions(words: &[u32]) -> Result<Vec<Instruction>, String> {
        let mut out = Vec::new();
        let mut i = 5;
        while i < words.len() {
            let count = (words[i] >> 16) as usize;
            if count == 0 || i + count > words.len() {
                return Err(format!("word {i}: bad instruction length {count}"));
            }
            out.push(Instruction {
                at: i,
                opcode: words[i] & 0xffff,
                operands: words[i + 1..i + count].to_vec(),
            });
            i += count;
        }
        Ok(out)
    }

    /// What the walk found in one module.
    #[derive(Debug, Default)]
    pub struct Report {
        /// Result ids of the OpSpecConstantTrue/False decorated SpecId = TERMINATE.
        pub terminate_ids: Vec<u32>,
        /// Its default (OpSpecConstantTrue: terminate unless the switch says otherwise).
        pub terminate_default: Option<bool>,
        /// Branches on TERMINATE (or on its negation, sides swapped).
        pub guards: usize,
        pub terminations: usize,
        pub guarded_terminations: usize,
        /// OpKill and OpDemoteToHelperInvocation.
        pub demotions: usize,
        pub guarded_demotions: usize,
        /// Each way the module breaks the rule, in words.
        pub problems: Vec<String>,
    }

    impl Report {
        pub fn ok(&self) -> bool {
            self.problems.is_empty()
        }
    }

    struct Block {
        label: u32,
        /// Instruction indices: the OpLabel and the terminator.
        first: usize,
        last: usize,
    }

    /// A branch on TERMINATE: the block it ends, the side taken when TERMINATE is true and
    /// the other side.
    struct Guard {
        block: u32,
        terminate_side: u32,
        demote_side: u32,
    }

    /// Walks `words` (a whole module) for the rule of END_FRAGMENT(), with TERMINATE's
    /// SpecId `terminate_id`. Robust to what the optimiser does to the macro's branch: an
    /// OpSelectionMerge before it (any instruction of the block may precede the branch), its
    /// false side folded into the merge block, a side that reaches its OpTerminateInvocation
    /// or its demotion through a straight chain of blocks (each the only successor of the one
    /// before and with no other predecessor), and a branch on the negated constant
    /// (OpLogicalNot or OpSpecConstantOp LogicalNot) with its sides swapped.
    pub fn check(words: &[u32], terminate_id: u32) -> Result<Report, String> {
        let ins = instructions(words)?;
        let mut report = Report::default();

        // The TERMINATE constant and its negations: id → polarity.
        let mut spec_ids: HashMap<u32, u32> = HashMap::new();
        for i in &ins {
            if i.opcode == op::DECORATE && i.arg(1) == DECORATION_SPEC_ID {
                spec_ids.insert(i.arg(0), i.arg(2));
            }
        }
        let mut polarity: HashMap<u32, bool> = HashMap::new();
        for i in &ins {
            if matches!(i.opcode, op::SPEC_CONSTANT_TRUE | op::SPEC_CONSTANT_FALSE)
                && spec_ids.get(&i.arg(1)) == Some(&terminate_id)
            {
                report.terminate_ids.push(i.arg(1));
                report.terminate_default = Some(i.opcode == op::SPEC_CONSTANT_TRUE);
                polarity.insert(i.arg(1), true);
            }
        }
        loop {
            let mut grew = false;
            for i in &ins {
                let negated = match i.opcode {
                    op::SPEC_CONSTANT_OP if i.arg(2) == op::LOGICAL_NOT => {
                        Some((i.arg(1), i.arg(3)))
                    }
                    op::LOGICAL_NOT => Some((i.arg(1), i.arg(2))),
                    _ => None,
                };
                if let Some((result, operand)) = negated {
                    if let Some(&p) = polarity.get(&operand) {
                        if let std::collections::hash_map::Entry::Vacant(e) = polarity.entry(result)
                        {
                            e.insert(!p);
                            grew = true;
                        }
                    }
                }
            }
            if !grew {
                break;
            }
        }

        // Blocks: from an OpLabel to the first terminator.
        let mut blocks: Vec<Block> = Vec::new();
        let mut block_of: Vec<Option<usize>> = vec![None; ins.len()];
        let mut open: Option<(u32, usize)> = None;
        for (k, i) in ins.iter().enumerate() {
            if i.opcode == op::LABEL {
                if let Some((label, _)) = open {
                    return Err(format!("word {}: block %{label} has no terminator", i.at));
                }
                open = Some((i.arg(0), k));
            }
            if let Some((_, _)) = open {
                block_of[k] = Some(blocks.len());
            }
            if TERMINATORS.contains(&i.opcode) {
                let Some((label, first)) = open.take() else {
                    return Err(format!("word {}: a terminator outside any block", i.at));
                };
                blocks.push(Block {
                    label,
                    first,
                    last: k,
                });
            }
        }
        if let Some((label, _)) = open {
            return Err(format!("block %{label} has no terminator"));
        }
        let index: HashMap<u32, usize> = blocks
            .iter()
            .enumerate()
            .map(|(n, b)| (b.label, n))
            .collect();
        let successors = |b: &Block| -> Vec<u32> {
            let t = &ins[b.last];
            match t.opcode {
                op::BRANCH => vec![t.arg(0)],
                op::BRANCH_CONDITIONAL => vec![t.arg(1), t.arg(2)],
                // Selector, default, then (literal, label) pairs (32-bit selectors: the
                // stages switch on ints).
                op::SWITCH => std::iter::once(t.arg(1))
                    .chain(t.operands.iter().skip(3).step_by(2).copied())
                    .collect(),
                _ => Vec::new(),
            }
        };
        let mut predecessors: HashMap<u32, Vec<u32>> = HashMap::new();
        for b in &blocks {
            for s in successors(b) {
                predecessors.entry(s).or_default().push(b.label);
            }
        }

        // The branches on TERMINATE.
        let mut guards = Vec::new();
        for b in &blocks {
            let t = &ins[b.last];
            if t.opcode != op::BRANCH_CONDITIONAL {
                continue;
            }
            if let Some(&p) = polarity.get(&t.arg(0)) {
                let (yes, no) = if p {
                    (t.arg(1), t.arg(2))
                } else {
                    (t.arg(2), t.arg(1))
                };
                guards.push(Guard {
                    block: b.label,
                    terminate_side: yes,
                    demote_side: no,
                });
            }
        }
        report.guards = guards.len();

        // The blocks one side of a guard reaches without any other way in: the side's first
        // block if only such guards branch to it (on that side), then a straight chain.
        let side_of = |start: u32, sources: &HashSet<u32>| -> Vec<u32> {
            let mut chain = Vec::new();
            let preds = predecessors.get(&start).cloned().unwrap_or_default();
            if preds.is_empty() || !preds.iter().all(|p| sources.contains(p)) {
                return chain;
            }
            let mut at = start;
            while let Some(&n) = index.get(&at) {
                if chain.contains(&at) {
                    break;
                }
                chain.push(at);
                let b = &blocks[n];
                if ins[b.last].opcode != op::BRANCH {
                    break;
                }
                let next = ins[b.last].arg(0);
                if predecessors.get(&next).map(Vec::as_slice) != Some(&[at][..]) {
                    break;
                }
                at = next;
            }
            chain
        };
        let mut under_terminate: HashSet<u32> = HashSet::new();
        let mut under_demote: HashSet<u32> = HashSet::new();
        for g in &guards {
            let sources = |side: &dyn Fn(&Guard) -> u32, start: u32| -> HashSet<u32> {
                guards
                    .iter()
                    .filter(|h| side(h) == start)
                    .map(|h| h.block)
                    .collect()
            };
            let t_sources = sources(&|h: &Guard| h.terminate_side, g.terminate_side);
            let d_sources = sources(&|h: &Guard| h.demote_side, g.demote_side);
            let t_chain = side_of(g.terminate_side, &t_sources);
            let d_chain = side_of(g.demote_side, &d_sources);
            let has = |chain: &[u32], ops: &[u32]| {
                chain.iter().any(|l| {
                    let b = &blocks[index[l]];
                    ins[b.first..=b.last]
                        .iter()
                        .any(|i| ops.contains(&i.opcode))
                })
            };
            if !has(&t_chain, &[op::TERMINATE_INVOCATION]) {
                report.problems.push(format!(
                    "the branch on TERMINATE ending block %{} does not terminate on its true \
                     side (%{})",
                    g.block, g.terminate_side
                ));
            }
            if !has(&d_chain, &[op::KILL, op::DEMOTE_TO_HELPER_INVOCATION]) {
                report.problems.push(format!(
                    "the branch on TERMINATE ending block %{} has no OpKill or \
                     OpDemoteToHelperInvocation on its false side (%{}): --no-terminate \
                     cannot demote there",
                    g.block, g.demote_side
                ));
            }
            under_terminate.extend(t_chain);
            under_demote.extend(d_chain);
        }

        for (k, i) in ins.iter().enumerate() {
            let label = block_of[k].map(|n| blocks[n].label);
            match i.opcode {
                op::TERMINATE_INVOCATION => {
                    report.terminations += 1;
                    if label.is_some_and(|l| under_terminate.contains(&l)) {
                        report.guarded_terminations += 1;
                    } else {
                        report.problems.push(format!(
                            "OpTerminateInvocation at word {} (block %{}) is reachable other \
                             than through the true side of a branch on TERMINATE",
                            i.at,
                            label.unwrap_or(0)
                        ));
                    }
                }
                op::KILL | op::DEMOTE_TO_HELPER_INVOCATION => {
                    report.demotions += 1;
                    if label.is_some_and(|l| under_demote.contains(&l)) {
                        report.guarded_demotions += 1;
                    } else {
                        report.problems.push(format!(
                            "{} at word {} (block %{}) is reachable other than through the \
                             false side of a branch on TERMINATE",
                            if i.opcode == op::KILL {
                                "OpKill"
                            } else {
                                "OpDemoteToHelperInvocation"
                            },
                            i.at,
                            label.unwrap_or(0)
                        ));
                    }
                }
                _ => {}
            }
        }
        if report.terminate_ids.len() > 1 {
            report.problems.push(format!(
                "{} constants carry TERMINATE's SpecId",
                report.terminate_ids.len()
            ));
        }
        Ok(report)
    }
}

use end_fragment::{op, Instruction, Report};

/// The stages that end fragments which write nothing (a ray that misses, a ray going the
/// wrong way, a fragment behind the near hit): each must do so through END_FRAGMENT().
const MAY_MISS: &[&str] = &[
    "pom.frag",
    "prism.frag",
    "tetra.frag",
    "tetra_smooth.frag",
    "tetra_near.frag",
    "traverse.frag",
    "slab.frag",
];

/// The stages that write every fragment they run, and why; they must not terminate or demote
/// at all (so no fragment of theirs escapes the switch either).
const ALWAYS_WRITE: &[(&str, &str)] = &[
    (
        "mesh.frag",
        "the plain base mesh: every rasterised fragment is the surface",
    ),
    (
        "plain.frag",
        "perf frames' constant-colour floor of the resolve: one colour, unconditionally",
    ),
    (
        "resolve.frag",
        "the deferred shading: the depth test (early fragment tests against the ray cast's \
         depth) picks the covered pixels, and every fragment that runs writes its colour",
    ),
    (
        "tess.frag",
        "the tessellated surface: every rasterised fragment is the displaced surface",
    ),
    (
        "wire.frag",
        "the wireframe overlay: one colour per line fragment",
    ),
];

fn module_words(name: &str, spirv: &[u8]) -> Vec<u32> {
    end_fragment::words(spirv).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn check(name: &str, words: &[u32]) -> Report {
    end_fragment::check(words, spec::id::TERMINATE).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn spirv_of(name: &str) -> &'static [u8] {
    shaders::ALL
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| *s)
        .unwrap_or_else(|| panic!("no stage {name} in shaders::ALL"))
}

/// The stage's GLSL without its `//` comments (the stages use no block comments).
fn glsl_code(name: &str) -> String {
    let path = format!("{}/glsl/{name}", env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    // A stage built twice (tetra.frag, tetra_smooth.frag) is a wrapper around its body in
    // include/<stage>_frag.glsl: that body is the stage's own code, so it is read with it.
    // Other includes are shared helpers and stay out (END_FRAGMENT is defined in one).
    for body in text
        .lines()
        .filter_map(|l| l.trim().strip_prefix("#include \""))
        .filter_map(|l| l.strip_suffix('"'))
        .filter(|f| f.ends_with("_frag.glsl") || f.ends_with("_vert.glsl"))
        .map(|f| format!("{}/glsl/include/{f}", env!("CARGO_MANIFEST_DIR")))
        .collect::<Vec<_>>()
    {
        text.push('\n');
        text.push_str(&std::fs::read_to_string(&body).unwrap_or_else(|e| panic!("{body}: {e}")));
    }
    assert!(
        !text.contains("/*"),
        "{path}: block comments are not stripped here"
    );
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every fragment stage of every method (all `*.frag` in `shaders::ALL`, each listed above as
/// missing or always writing, so a new stage fails here until it is classified): in the
/// stages that may miss, every OpTerminateInvocation lies on the true side of a branch on
/// TERMINATE whose false side demotes, every demotion on such a false side, at least one
/// guarded termination per stage, and TERMINATE defaults to true; the stages that always
/// write neither terminate nor demote. The sources agree: the missing stages call
/// END_FRAGMENT(), the others end nothing. Negative controls: the next test.
#[test]
fn every_fragment_that_writes_nothing_ends_through_the_terminate_switch() {
    let frags: Vec<&str> = shaders::ALL
        .iter()
        .map(|(n, _)| *n)
        .filter(|n| n.ends_with(".frag"))
        .collect();
    for f in &frags {
        let listed =
            MAY_MISS.contains(f) as usize + ALWAYS_WRITE.iter().filter(|(n, _)| n == f).count();
        assert_eq!(
            listed, 1,
            "{f}: list it in MAY_MISS or ALWAYS_WRITE (with the reason), exactly once"
        );
    }
    for name in MAY_MISS.iter().chain(ALWAYS_WRITE.iter().map(|(n, _)| n)) {
        assert!(frags.contains(name), "{name} is listed but not built");
    }
    let mut table = Vec::new();
    for name in MAY_MISS {
        let r = check(name, &module_words(name, spirv_of(name)));
        table.push(format!(
            "{name:16} {} terminations ({} guarded), {} demotions ({} guarded), {} branches on TERMINATE",
            r.terminations, r.guarded_terminations, r.demotions, r.guarded_demotions, r.guards
        ));
        assert!(
            r.ok(),
            "{name}: {} problems:\n{}",
            r.problems.len(),
            r.problems.join("\n")
        );
        assert!(
            r.guarded_terminations >= 1 && r.guarded_demotions >= 1,
            "{name} may miss but has {} guarded terminations and {} guarded demotions",
            r.guarded_terminations,
            r.guarded_demotions
        );
        assert_eq!(r.terminations, r.guarded_terminations);
        assert_eq!(r.demotions, r.guarded_demotions);
        assert_eq!(
            r.terminate_default,
            Some(true),
            "{name}: TERMINATE must be a boolean specialisation constant defaulting to true"
        );
        let src = glsl_code(name);
        assert!(
            src.contains("END_FRAGMENT()"),
            "{name} may miss but does not call END_FRAGMENT()"
        );
        // Its forward-shading build (`--shading forward`) ends its misses the same way.
        if let Some((_, _, twin)) = shaders::FORWARD.iter().find(|(n, _, _)| n == name) {
            let f = check(name, &module_words(name, twin));
            assert!(
                f.ok() && f.guarded_terminations >= 1 && f.guarded_demotions >= 1,
                "{name} (FORWARD_SHADING): {:?}",
                f.problems
            );
            assert_eq!(
                (f.terminations, f.demotions, f.terminate_default),
                (f.guarded_terminations, f.guarded_demotions, Some(true)),
                "{name} (FORWARD_SHADING)"
            );
        }
    }
    for (name, why) in ALWAYS_WRITE {
        let r = check(name, &module_words(name, spirv_of(name)));
        table.push(format!(
            "{name:16} {} terminations, {} demotions (always writes: {why})",
            r.terminations, r.demotions
        ));
        assert_eq!(
            (r.terminations, r.demotions),
            (0, 0),
            "{name} is listed as always writing ({why}) but terminates or demotes"
        );
        let src = glsl_code(name);
        for word in ["END_FRAGMENT", "discard", "terminateInvocation", "demote"] {
            assert!(
                !src.contains(word),
                "{name} is listed as always writing ({why}) but its source says {word}"
            );
        }
    }
    eprintln!("{}", table.join("\n"));
}

/// The first instruction for which `pick` holds.
fn find(words: &[u32], pick: impl Fn(&Instruction) -> bool) -> Option<Instruction> {
    end_fragment::instructions(words)
        .unwrap()
        .into_iter()
        .find(|i| pick(i))
}

/// `words` with the condition of its first branch on TERMINATE replaced by another boolean:
/// another boolean specialisation constant (pom's BUMP, the ray cast's EARLY_OUT…), else the
/// condition of a branch that is not on TERMINATE (a comparison's result).
fn unguard_one(words: &[u32], report: &Report) -> Vec<u32> {
    let terminate = &report.terminate_ids;
    let guard = find(words, |i| {
        i.opcode == op::BRANCH_CONDITIONAL && terminate.contains(&i.operands[0])
    })
    .expect("a branch on TERMINATE");
    let other = find(words, |i| {
        matches!(i.opcode, op::SPEC_CONSTANT_TRUE | op::SPEC_CONSTANT_FALSE)
            && !terminate.contains(&i.operands[1])
    })
    .map(|i| i.operands[1])
    .or_else(|| {
        find(words, |i| {
            i.opcode == op::BRANCH_CONDITIONAL && !terminate.contains(&i.operands[0])
        })
        .map(|i| i.operands[0])
    })
    .expect("another boolean in the module");
    let mut patched = words.to_vec();
    patched[guard.at + 1] = other;
    patched
}

/// The negative controls of the check above: it rejects
/// - every stage that may miss with one branch on TERMINATE rewritten to branch on another
///   boolean (one termination and its demotion become reachable without TERMINATE), and pom
///   also with a guard's sides swapped, and with a guard's demotion removed (OpNop in place of
///   OpDemoteToHelperInvocation, OpUnreachable in place of OpKill): the same words otherwise;
/// - pom with a guard's demotion turned into OpTerminateInvocation, as glslang 12 compiles
///   `discard` under SPIR-V 1.6: with it --no-terminate would do nothing.
#[test]
fn the_terminate_check_rejects_a_termination_outside_the_switch() {
    for name in MAY_MISS {
        let words = module_words(name, spirv_of(name));
        let base = check(name, &words);
        assert!(base.ok(), "{name}: {:?}", base.problems);
        let patched = check(name, &unguard_one(&words, &base));
        assert!(!patched.ok(), "{name}: an unguarded termination passes");
        assert_eq!(patched.terminations, base.terminations, "{name}");
        assert_eq!(
            patched.guarded_terminations + 1,
            base.guarded_terminations,
            "{name}: exactly the rewritten guard's termination is unguarded: {:?}",
            patched.problems
        );
        assert_eq!(patched.guards + 1, base.guards, "{name}");
    }

    let pom = module_words("pom.frag", shaders::POM_FRAG);
    let base = check("pom.frag", &pom);
    assert!(base.ok(), "{:?}", base.problems);
    // The sides swapped: terminate when TERMINATE is false.
    let guard = find(&pom, |i| {
        i.opcode == op::BRANCH_CONDITIONAL && base.terminate_ids.contains(&i.operands[0])
    })
    .unwrap();
    let mut swapped = pom.clone();
    swapped.swap(guard.at + 2, guard.at + 3);
    let r = check("pom.frag (sides swapped)", &swapped);
    assert!(!r.ok(), "terminating on TERMINATE = false passes");
    assert!(r.guarded_terminations < base.guarded_terminations);
    // A guard's demotion removed: its false side falls through without demoting.
    let demotion = find(&pom, |i| {
        matches!(i.opcode, op::DEMOTE_TO_HELPER_INVOCATION | op::KILL)
    })
    .expect("pom demotes somewhere");
    let mut removed = pom.clone();
    removed[demotion.at] = if demotion.opcode == op::KILL {
        (1 << 16) | op::UNREACHABLE
    } else {
        (1 << 16) | op::NOP
    };
    let r = check("pom.frag (demotion removed)", &removed);
    assert!(!r.ok(), "a guard that does not demote passes");
    assert_eq!(r.demotions + 1, base.demotions);
    assert!(
        r.problems.iter().any(|p| p.contains("false side")),
        "{:?}",
        r.problems
    );

    // The no-op switch: a guard's demotion turned into a termination (what Debian's glslang
    // 12 emits for `discard` under SPIR-V 1.6), so both sides terminate and --no-terminate
    // would change nothing. The same word count, so the offsets of the rest stay.
    let demote = find(&pom, |i| i.opcode == op::DEMOTE_TO_HELPER_INVOCATION)
        .expect("pom demotes with OpDemoteToHelperInvocation");
    // The demotion does not end its block, a termination does: the demotion becomes a
    // no-op and the block's closing OpBranch (2 words) a no-op and the termination.
    let mut noop = pom.clone();
    let mut at = demote.at + 1;
    while noop[at] & 0xffff != op::BRANCH {
        at += (noop[at] >> 16) as usize;
    }
    assert_eq!(noop[at] >> 16, 2, "OpBranch is two words");
    noop[demote.at] = (1 << 16) | op::NOP;
    noop[at] = (1 << 16) | op::NOP;
    noop[at + 1] = (1 << 16) | op::TERMINATE_INVOCATION;
    let r = check("pom.frag (discard as a termination)", &noop);
    assert!(!r.ok(), "a switch whose false side terminates passes");
    assert_eq!(
        (r.terminations, r.demotions),
        (base.terminations + 1, base.demotions - 1)
    );
    assert!(
        r.problems.iter().any(|p| p.contains("false side")),
        "{:?}",
        r.problems
    );
}
