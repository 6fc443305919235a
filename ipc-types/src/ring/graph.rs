//! A set's graph: checked, and drawn.

use super::{Read, Spec, supervisor};
use crate::topics;

/// What is wrong with a set's graph.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Problem {
    /// Two processes write one service.
    #[error("{topic} has {count} publishers: {}", by.join(", "))]
    TwoPublishers {
        /// The service.
        topic: &'static str,
        /// How many write it.
        count: usize,
        /// Who.
        by: Vec<&'static str>,
    },
    /// An input nobody writes.
    #[error("{stage} reads {topic}, which nothing in the set writes")]
    Unfed {
        /// The reader.
        stage: &'static str,
        /// The service.
        topic: &'static str,
    },
    /// A process other than the base reads the ground truth.
    #[error("{stage} reads {}: only the base and the tap may", topics::TRUTH.name)]
    ReadsTruth {
        /// The reader.
        stage: &'static str,
    },
    /// Tick k waits on itself: a cycle of gating edges with no declared
    /// backward edge.
    #[error("the ring has a cycle without a backward edge: {}", path.join(" -> "))]
    Cycle {
        /// The processes round it.
        path: Vec<&'static str>,
    },
    /// No base (simulator, bridge or replay), or more than one.
    #[error("a set needs exactly one base; this one has {0}")]
    Bases(usize),
}

/// Checks a set's processes (the supervisor is added): exactly one base;
/// every service written by one process at most, every required input fed;
/// `sim/truth` read by nobody but the base; the gating edges acyclic.
pub fn check(set: &[&'static Spec]) -> Vec<Problem> {
    let mut all: Vec<&'static Spec> = set.to_vec();
    all.push(supervisor());
    let mut problems = Vec::new();
    let bases = all.iter().filter(|s| s.base).count();
    if bases != 1 {
        problems.push(Problem::Bases(bases));
    }
    let writers = |topic: &str| -> Vec<&'static str> {
        all.iter()
            .filter(|s| s.outputs.contains(&topic))
            .map(|s| s.name)
            .collect()
    };
    let mut topics_written: Vec<&'static str> =
        all.iter().flat_map(|s| s.outputs.iter().copied()).collect();
    topics_written.sort_unstable();
    topics_written.dedup();
    for topic in topics_written {
        let by = writers(topic);
        if by.len() > 1 {
            problems.push(Problem::TwoPublishers {
                topic,
                count: by.len(),
                by,
            });
        }
    }
    for s in &all {
        for i in s.inputs {
            if i.topic == topics::TRUTH.name && !s.base {
                problems.push(Problem::ReadsTruth { stage: s.name });
            }
            if !i.optional && writers(i.topic).is_empty() {
                problems.push(Problem::Unfed {
                    stage: s.name,
                    topic: i.topic,
                });
            }
        }
    }
    if let Some(path) = cycle(&all) {
        problems.push(Problem::Cycle { path });
    }
    problems
}

/// A cycle of gating edges (writer → reader), if any.
fn cycle(all: &[&'static Spec]) -> Option<Vec<&'static str>> {
    let next = |k: usize| -> Vec<usize> {
        (0..all.len())
            .filter(|&j| {
                all[j]
                    .inputs
                    .iter()
                    .any(|i| i.read.gates() && all[k].outputs.contains(&i.topic) && !i.optional)
            })
            .collect()
    };
    // Depth-first, colouring: 0 unseen, 1 on the path, 2 done.
    fn visit(
        k: usize,
        next: &dyn Fn(usize) -> Vec<usize>,
        colour: &mut [u8],
        path: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        colour[k] = 1;
        path.push(k);
        for j in next(k) {
            if colour[j] == 1 {
                let from = path.iter().position(|&p| p == j).unwrap_or(0);
                let mut c = path[from..].to_vec();
                c.push(j);
                return Some(c);
            }
            if colour[j] == 0
                && let Some(c) = visit(j, next, colour, path)
            {
                return Some(c);
            }
        }
        path.pop();
        colour[k] = 2;
        None
    }
    let mut colour = vec![0u8; all.len()];
    for k in 0..all.len() {
        if colour[k] == 0
            && let Some(c) = visit(k, &next, &mut colour, &mut Vec::new())
        {
            return Some(c.into_iter().map(|k| all[k].name).collect());
        }
    }
    None
}

/// The edges of a set's graph (the supervisor added): writer, reader,
/// service, how it is read.
pub fn edges(set: &[&'static Spec]) -> Vec<(&'static str, &'static str, &'static str, Read)> {
    let mut all: Vec<&'static Spec> = set.to_vec();
    all.push(supervisor());
    let mut out = Vec::new();
    for r in &all {
        for i in r.inputs {
            for w in all.iter().filter(|w| w.outputs.contains(&i.topic)) {
                out.push((w.name, r.name, i.topic, i.read));
            }
        }
    }
    out
}

/// The graph as Graphviz DOT: gating edges solid, backward edges dashed,
/// the others dotted.
pub fn dot(name: &str, set: &[&'static Spec]) -> String {
    let mut s = format!("digraph \"{name}\" {{\n  rankdir=LR;\n  node [shape=box];\n");
    for (w, r, topic, read) in edges(set) {
        let style = match read {
            Read::Previous => "dashed",
            _ if read.gates() => "solid",
            _ => "dotted",
        };
        s.push_str(&format!(
            "  \"{w}\" -> \"{r}\" [label=\"{topic}\\n{}\", style={style}];\n",
            read.name()
        ));
    }
    s.push_str("}\n");
    s
}

/// The graph as text: one line per edge.
pub fn text(set: &[&'static Spec]) -> String {
    let edges = edges(set);
    let wide = |f: fn(&(&str, &str, &str, Read)) -> usize| edges.iter().map(f).max().unwrap_or(0);
    let (ww, rw, tw) = (
        wide(|e| e.0.len()),
        wide(|e| e.1.len()),
        wide(|e| e.2.len()),
    );
    edges
        .iter()
        .map(|(w, r, t, read)| format!("{w:<ww$} -> {r:<rw$}  {t:<tw$}  {}\n", read.name()))
        .collect()
}
