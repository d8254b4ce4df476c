//! Finding the writes of a generated function that repeat one shape along an index, so that
//! they are emitted as one loop instead of one statement each.
//!
//! This module owns the *shape* of a write and the runs of writes that share it. A write puts
//! one expression into one slot of an output slice (`out[7]`, `values[12]`) and has an
//! *anchor*, the index its states are counted from (the equation's row for a residual, the
//! column for a Jacobian value). Its shape is the expression tree with every state and rate
//! written as an offset from the anchor (`y[anchor − 1]`) and every other leaf — numbers,
//! parameters, time, `c_j`, modes, cached parameter-only values — as itself. Writes of one
//! shape whose slots and anchors both advance by constant steps form a *run*: the loop
//! `for i in 0..len` evaluating the first write's expression with its states shifted by
//! `i · anchor step` writes exactly what the unrolled statements would have written, in the
//! same arithmetic (the tree is the same, operand for operand). A chain of a thousand masses
//! is then a handful of loops, and its generated code grows with the number of distinct
//! shapes rather than with the number of masses.
//!
//! Runs shorter than [`MIN_RUN`] stay unrolled, so small models (whose code is read more than
//! it is compiled) keep one commented statement per equation. Shapes are compared as trees;
//! a tree larger than [`MAX_SHAPE`] tokens (a deep sharing that would expand badly) has no
//! shape and stays unrolled. This module knows nothing of Rust syntax.

use std::collections::{BTreeMap, HashMap};

use model_dsl::expr::{ExprId, ExprPool, Node, SymId};

use crate::emit::Split;

/// The shortest run emitted as a loop.
pub(crate) const MIN_RUN: usize = 16;

/// The largest shape compared, in tokens.
const MAX_SHAPE: usize = 4096;

/// One write of a generated function: `expr` into slot `slot`, its states counted from
/// `anchor`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Write {
    pub(crate) slot: usize,
    pub(crate) anchor: usize,
    pub(crate) expr: ExprId,
}

/// Writes of one shape (indices into the caller's list, by ascending slot), their slots advancing by
/// `slot_step` and their anchors by `anchor_step`. A shape that reads no state does not
/// depend on its anchor: its run has `anchor_step` 0 and only its slots in step.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Run {
    pub(crate) writes: Vec<usize>,
    pub(crate) slot_step: usize,
    pub(crate) anchor_step: usize,
}

/// What a symbol is to the shape: a state's value or rate by its index, or anything else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    Value(usize),
    Rate(usize),
    Other,
}

/// The runs of at least [`MIN_RUN`] writes among `writes`; every other write stays single.
/// `given` are the cached nodes (leaves of a shape, by identity), `split` the products
/// evaluated by groups (their operands as the emission sees them), `role` tells states from
/// other symbols.
pub(crate) fn runs(
    pool: &ExprPool,
    split: &Split,
    given: &BTreeMap<ExprId, proc_macro2::Ident>,
    role: &dyn Fn(SymId) -> Role,
    writes: &[Write],
) -> Vec<Run> {
    if writes.len() < MIN_RUN {
        return Vec::new();
    }
    let shaper = Shaper {
        pool,
        split,
        given,
        role,
    };
    // Writes by shape, in the order of the list, and whether the shape reads a state.
    let mut classes: HashMap<Vec<i64>, (bool, Vec<usize>)> = HashMap::new();
    for (k, w) in writes.iter().enumerate() {
        let mut shape = Vec::new();
        let mut anchored = false;
        if shaper.shape(w.expr, w.anchor, &mut shape, &mut anchored) {
            let class = classes.entry(shape).or_insert((anchored, Vec::new()));
            class.1.push(k);
        }
    }
    let mut runs: Vec<Run> = classes
        .into_values()
        .filter(|(_, members)| members.len() >= MIN_RUN)
        .flat_map(|(anchored, members)| progressions(writes, &members, anchored))
        .collect();
    runs.sort_by_key(|r| r.writes[0]);
    runs
}

/// How many of the next unclaimed members a progression's second member is sought among
/// (several progressions of one shape interleave: the columns of a band in one shape).
const CANDIDATES: usize = 8;

/// Arithmetic progressions (in slot and, when `anchored`, in anchor, both increasing) of at
/// least [`MIN_RUN`] writes among `members` (indices into `writes`): from each
/// member not yet in a run, the longest progression through one of the next few members.
fn progressions(writes: &[Write], members: &[usize], anchored: bool) -> Vec<Run> {
    let anchor = |k: usize| if anchored { writes[k].anchor } else { 0 };
    // By slot, which need not be the order of the list (∂F/∂y is listed row by row and
    // written in the pattern's column order).
    let mut members = members.to_vec();
    members.sort_by_key(|&k| writes[k].slot);
    let by_slot: HashMap<usize, usize> = members.iter().map(|&k| (writes[k].slot, k)).collect();
    let mut claimed: std::collections::HashSet<usize> = std::collections::HashSet::new();
    let mut runs = Vec::new();
    for (i, &a) in members.iter().enumerate() {
        if claimed.contains(&a) {
            continue;
        }
        let mut best: Option<Run> = None;
        for &b in members[i + 1..]
            .iter()
            .filter(|k| !claimed.contains(k))
            .take(CANDIDATES)
        {
            let slot_step = writes[b].slot - writes[a].slot;
            let Some(anchor_step) = anchor(b)
                .checked_sub(anchor(a))
                .filter(|&s| s > 0 || !anchored)
            else {
                continue;
            };
            let mut run = vec![a];
            let mut last = a;
            while let Some(&next) = by_slot.get(&(writes[last].slot + slot_step)) {
                if claimed.contains(&next) || anchor(next) != anchor(last) + anchor_step {
                    break;
                }
                run.push(next);
                last = next;
            }
            if run.len() >= MIN_RUN && best.as_ref().is_none_or(|r| run.len() > r.writes.len()) {
                best = Some(Run {
                    writes: run,
                    slot_step,
                    anchor_step,
                });
            }
        }
        if let Some(run) = best {
            claimed.extend(run.writes.iter().copied());
            runs.push(run);
        }
    }
    runs
}

/// Consecutive blocks of `period` terms of one sum that share a shape, counted from each
/// block's anchor (the smallest index of a state it reads): `blocks` blocks from term
/// `start`, their anchors `anchor`, `anchor + anchor_step`, …. The first block is evaluated
/// where it stands; the others in a loop, term by term in their order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Segment {
    pub(crate) start: usize,
    pub(crate) period: usize,
    pub(crate) blocks: usize,
    pub(crate) anchor: usize,
    pub(crate) anchor_step: usize,
}

impl Segment {
    /// One past the segment's last term.
    pub(crate) fn end(&self) -> usize {
        self.start + self.period * self.blocks
    }
}

/// The longest period of a repeated block of terms looked for (a spring's quadratic and
/// quartic energy terms alternate: period 2).
const MAX_PERIOD: usize = 4;

/// The sums of a function that are evaluated partly in loops, and what each symbol is.
#[derive(Clone, Debug, Default)]
pub(crate) struct Rolled {
    pub(crate) sums: BTreeMap<ExprId, Vec<Segment>>,
    pub(crate) roles: BTreeMap<SymId, Role>,
}

impl Rolled {
    /// What `s` is: a state's value or rate, or another symbol.
    pub(crate) fn role(&self, s: SymId) -> Role {
        self.roles.get(&s).copied().unwrap_or(Role::Other)
    }

    /// Whether term `k` of the sum `e` is evaluated in a loop (not where it stands).
    pub(crate) fn in_loop(&self, e: ExprId, k: usize) -> bool {
        self.sums.get(&e).is_some_and(|segments| {
            segments
                .iter()
                .any(|s| k >= s.start + s.period && k < s.end())
        })
    }
}

/// The segments of at least [`MIN_RUN`] terms of one shape in the sums reachable from
/// `roots` (through the operands the emission sees: `split`'s groups, not into `given`).
/// `roles` tells states from other symbols.
pub(crate) fn sums(
    pool: &ExprPool,
    split: &Split,
    given: &BTreeMap<ExprId, proc_macro2::Ident>,
    roles: BTreeMap<SymId, Role>,
    roots: &[ExprId],
) -> Rolled {
    let role = |s: SymId| roles.get(&s).copied().unwrap_or(Role::Other);
    let shaper = Shaper {
        pool,
        split,
        given,
        role: &role,
    };
    let mut sums = BTreeMap::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut stack = roots.to_vec();
    while let Some(n) = stack.pop() {
        if !seen.insert(n) || given.contains_key(&n) {
            continue;
        }
        match split.get(&n) {
            Some((group, rest)) => {
                stack.push(*group);
                stack.extend(rest.iter().copied());
            }
            None => stack.extend(pool.node(n).children()),
        }
        let Node::Add(terms) = pool.node(n) else {
            continue;
        };
        if terms.len() < MIN_RUN {
            continue;
        }
        let segments = segments_of(&shaper, &role, terms);
        if !segments.is_empty() {
            sums.insert(n, segments);
        }
    }
    Rolled { sums, roles }
}

/// The segments of a sum's `terms`: from each term, the period whose run of equal blocks
/// covers the most terms (at least [`MIN_RUN`] terms in at least two blocks).
fn segments_of(
    shaper: &Shaper<'_>,
    role: &dyn Fn(SymId) -> Role,
    terms: &[ExprId],
) -> Vec<Segment> {
    let pool = shaper.pool;
    // A block's anchor and shape (None: it reads no state, or is too large).
    let block = |start: usize, period: usize| -> Option<(usize, Vec<i64>)> {
        let block = terms.get(start..start + period)?;
        let anchor = block
            .iter()
            .flat_map(|&term| pool.free_symbols(term))
            .filter_map(|s| match role(s) {
                Role::Value(j) | Role::Rate(j) => Some(j),
                Role::Other => None,
            })
            .min()?;
        let mut shape = Vec::new();
        let mut anchored = false;
        block
            .iter()
            .all(|&term| shaper.shape(term, anchor, &mut shape, &mut anchored))
            .then_some((anchor, shape))
    };
    let mut segments = Vec::new();
    let mut start = 0;
    while start + MIN_RUN <= terms.len() {
        let mut best: Option<Segment> = None;
        for period in 1..=MAX_PERIOD {
            let Some((a0, shape)) = block(start, period) else {
                continue;
            };
            let Some((a1, next)) = block(start + period, period) else {
                continue;
            };
            if next != shape || a1 <= a0 {
                continue;
            }
            let step = a1 - a0;
            let mut blocks = 2;
            let mut last = a1;
            while let Some((a, sh)) = block(start + blocks * period, period) {
                if sh != shape || a != last + step {
                    break;
                }
                blocks += 1;
                last = a;
            }
            let segment = Segment {
                start,
                period,
                blocks,
                anchor: a0,
                anchor_step: step,
            };
            let covered = |s: &Segment| s.end() - s.start;
            if covered(&segment) >= MIN_RUN && best.is_none_or(|b| covered(&segment) > covered(&b))
            {
                best = Some(segment);
            }
        }
        match best {
            Some(segment) => {
                start = segment.end();
                segments.push(segment);
            }
            None => start += 1,
        }
    }
    segments
}

struct Shaper<'a> {
    pool: &'a ExprPool,
    split: &'a Split,
    given: &'a BTreeMap<ExprId, proc_macro2::Ident>,
    role: &'a dyn Fn(SymId) -> Role,
}

/// Token tags of a shape (operators carry their arity).
const TAG_GIVEN: i64 = -1;
const TAG_RATIONAL: i64 = -2;
const TAG_FLOAT: i64 = -3;
const TAG_PI: i64 = -4;
const TAG_SYM: i64 = -5;
const TAG_VALUE: i64 = -6;
const TAG_RATE: i64 = -7;
const TAG_ADD: i64 = -8;
const TAG_MUL: i64 = -9;
const TAG_POW: i64 = -10;
const TAG_CALL: i64 = -11;
const TAG_SPLIT: i64 = -12;

impl Shaper<'_> {
    /// Appends the shape of `e` (states relative to `anchor`) to `out`, setting `anchored` if
    /// it reads a state; false when it grows beyond [`MAX_SHAPE`].
    fn shape(&self, e: ExprId, anchor: usize, out: &mut Vec<i64>, anchored: &mut bool) -> bool {
        if out.len() > MAX_SHAPE {
            return false;
        }
        if self.given.contains_key(&e) {
            out.extend([TAG_GIVEN, e.index() as i64]);
            return true;
        }
        let offset = |state: usize| state as i64 - anchor as i64;
        let children: Vec<ExprId> = match self.split.get(&e) {
            Some((group, rest)) => {
                out.extend([TAG_SPLIT, rest.len() as i64 + 1]);
                std::iter::once(*group)
                    .chain(rest.iter().copied())
                    .collect()
            }
            None => {
                match self.pool.node(e) {
                    Node::Rational(r) => out.extend([TAG_RATIONAL, r.num(), r.den()]),
                    Node::Float(x) => out.extend([TAG_FLOAT, x.value().to_bits() as i64]),
                    Node::Pi => out.push(TAG_PI),
                    Node::Sym(s) => match (self.role)(*s) {
                        Role::Value(j) => {
                            *anchored = true;
                            out.extend([TAG_VALUE, offset(j)]);
                        }
                        Role::Rate(j) => {
                            *anchored = true;
                            out.extend([TAG_RATE, offset(j)]);
                        }
                        Role::Other => out.extend([TAG_SYM, s.index() as i64]),
                    },
                    Node::Add(c) => out.extend([TAG_ADD, c.len() as i64]),
                    Node::Mul(c) => out.extend([TAG_MUL, c.len() as i64]),
                    Node::Pow(..) => out.push(TAG_POW),
                    Node::Call(f, c) => out.extend([TAG_CALL, *f as i64, c.len() as i64]),
                }
                self.pool.node(e).children().collect()
            }
        };
        children
            .into_iter()
            .all(|c| self.shape(c, anchor, out, anchored))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(slot: usize, anchor: usize, expr: ExprId) -> Write {
        Write { slot, anchor, expr }
    }

    /// y[i+1] − y[i] for i in 0..n, in slots 0..n: one shape, one run; a different last
    /// write breaks it off. (Operands keep the pool's canonical order, which follows node
    /// creation; the leaves are made first so that every difference has the same order.)
    #[test]
    fn differences_along_a_chain_are_one_run() {
        let mut pool = ExprPool::new();
        let n = 40;
        let ys: Vec<SymId> = (0..=n).map(|i| pool.new_symbol(&format!("y{i}"))).collect();
        let k = pool.new_symbol("k");
        let leaves: Vec<ExprId> = ys.iter().map(|&y| pool.sym(y)).collect();
        let mut writes = Vec::new();
        for i in 0..n {
            let (a, b) = (leaves[i + 1], leaves[i]);
            let d = pool.sub(a, b);
            let kk = pool.sym(k);
            let e = pool.mul(kk, d);
            writes.push(write(i, i, e));
        }
        let odd = pool.sym(ys[0]);
        writes.push(write(n, n, odd));
        let role = |s: SymId| match ys.iter().position(|&y| y == s) {
            Some(j) => Role::Value(j),
            None => Role::Other,
        };
        let found = runs(&pool, &Split::new(), &BTreeMap::new(), &role, &writes);
        assert_eq!(
            found,
            vec![Run {
                writes: (0..n).collect(),
                slot_step: 1,
                anchor_step: 1,
            }]
        );
    }

    /// Entries of a tridiagonal matrix in column order: every third slot has one shape; a
    /// run needs both the slots and the anchors in step; short classes stay single.
    #[test]
    fn strided_slots_and_short_classes() {
        let mut pool = ExprPool::new();
        let n = 20;
        let ys: Vec<SymId> = (0..n).map(|i| pool.new_symbol(&format!("y{i}"))).collect();
        let mut writes = Vec::new();
        for (j, &s) in ys.iter().enumerate() {
            let y = pool.sym(s);
            let two = pool.int(2);
            let sub = pool.mul(two, y);
            let sin = pool.sin(y);
            writes.push(write(3 * j, j, sub));
            writes.push(write(3 * j + 1, j, sin));
            // The same number for every column: a shape that reads no state, so that its
            // run needs only its slots in step.
            let c = pool.int(1);
            writes.push(write(3 * j + 2, j, c));
        }
        let role = |s: SymId| match ys.iter().position(|&y| y == s) {
            Some(j) => Role::Value(j),
            None => Role::Other,
        };
        let found = runs(&pool, &Split::new(), &BTreeMap::new(), &role, &writes);
        assert_eq!(found.len(), 3);
        for (m, run) in found.iter().enumerate() {
            assert_eq!(run.writes, (0..n).map(|j| 3 * j + m).collect::<Vec<_>>());
            let anchor_step = if m == 2 { 0 } else { 1 };
            assert_eq!((run.slot_step, run.anchor_step), (3, anchor_step));
        }
        // Fifteen writes of one shape are too few.
        let short = &writes[..3 * 15];
        assert!(runs(&pool, &Split::new(), &BTreeMap::new(), &role, short).is_empty());
    }

    /// A sum of alternating squares and fourth powers of differences along a chain, after
    /// one odd term: one segment of period 2 from the second term; a sum of too few terms
    /// has none.
    #[test]
    fn alternating_terms_of_a_sum_are_one_segment_of_period_two() {
        let mut pool = ExprPool::new();
        let n = 20;
        let ys: Vec<SymId> = (0..=n).map(|i| pool.new_symbol(&format!("y{i}"))).collect();
        let leaves: Vec<ExprId> = ys.iter().map(|&y| pool.sym(y)).collect();
        let mut terms = vec![pool.int(7)];
        for i in 0..n {
            let d = pool.sub(leaves[i + 1], leaves[i]);
            terms.push(pool.powi(d, 2));
            terms.push(pool.powi(d, 4));
        }
        let sum = pool.sum(&terms);
        let roles: BTreeMap<SymId, Role> = ys
            .iter()
            .enumerate()
            .map(|(j, &y)| (y, Role::Value(j)))
            .collect();
        let Node::Add(canonical) = pool.node(sum).clone() else {
            panic!("a sum")
        };
        let rolled = sums(
            &pool,
            &Split::new(),
            &BTreeMap::new(),
            roles.clone(),
            &[sum],
        );
        let segments = &rolled.sums[&sum];
        assert_eq!(segments.len(), 1, "{segments:?}");
        let segment = segments[0];
        assert_eq!((segment.period, segment.anchor_step), (2, 1));
        assert!(segment.blocks >= n - 1, "{segment:?}");
        assert!(rolled.in_loop(sum, segment.start + 2));
        assert!(!rolled.in_loop(sum, segment.start + 1));
        assert_eq!(segment.end(), canonical.len().min(segment.end()));
        let short = pool.sum(&terms[..9]);
        assert!(
            sums(&pool, &Split::new(), &BTreeMap::new(), roles, &[short])
                .sums
                .is_empty()
        );
    }
}
