//! The pool's storage: nodes, the interning table, the symbol table and the per-node sets of
//! free symbols (sorted lists while small, bit sets beyond, so that a node in a few of many
//! symbols — a term of a chain of thousands of coordinates — costs its few symbols, not a bit
//! per symbol of the model).
//!
//! This module owns insertion (`intern`) and the read-only accessors; it does not canonicalise
//! (that is `canon`), so nothing outside this folder may call `intern` directly.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

use super::number::{FloatBits, Num, Rational};
use super::{ExprId, Node, SymId};

/// A small, fast, deterministic hasher for ids and nodes (the multiply-rotate scheme of
/// rustc's `FxHasher`).
/// The maps using it are only ever looked up, never iterated into output.
#[derive(Clone, Copy, Default)]
pub(crate) struct FxHasher {
    hash: u64,
}

impl FxHasher {
    const SEED: u64 = 0xf135_7aea_2e62_a9c5;

    fn add(&mut self, word: u64) {
        self.hash = self.hash.wrapping_add(word).wrapping_mul(Self::SEED);
    }
}

impl Hasher for FxHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }
    fn write_u16(&mut self, i: u16) {
        self.add(u64::from(i));
    }
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    fn finish(&self) -> u64 {
        self.hash.rotate_left(26)
    }
}

pub(crate) type FxBuild = BuildHasherDefault<FxHasher>;

/// Up to how many symbols a node's set of free symbols is a sorted list ([`SymSet::Sparse`]).
const SPARSE_SYMBOLS: usize = 16;

/// A node's set of free symbols, in one canonical form per set (so that equal sets are equal
/// values): the ascending symbol indices for at most [`SPARSE_SYMBOLS`] symbols, a bit set
/// without trailing zero words for more.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(super) enum SymSet {
    Sparse(Box<[u32]>),
    Dense(Box<[u64]>),
}

/// The symbols of a [`SymSet`], ascending.
struct Symbols<'a> {
    sparse: std::slice::Iter<'a, u32>,
    dense: &'a [u64],
    word: usize,
    bits: u64,
}

impl Iterator for Symbols<'_> {
    type Item = SymId;

    fn next(&mut self) -> Option<SymId> {
        if let Some(&s) = self.sparse.next() {
            return Some(SymId(s));
        }
        while self.bits == 0 {
            self.word += 1;
            self.bits = *self.dense.get(self.word)?;
        }
        let b = self.bits.trailing_zeros();
        self.bits &= self.bits - 1;
        Some(SymId(self.word as u32 * 64 + b))
    }
}
pub(crate) type FxHashMap<K, V> = HashMap<K, V, FxBuild>;
pub(crate) type FxHashSet<K> = HashSet<K, FxBuild>;

/// The hash-consed expression pool; see the module doc of `expr` for its invariants and the
/// canonical form.
#[derive(Clone, Debug)]
pub struct ExprPool {
    pub(super) nodes: Vec<Node>,
    pub(super) interned: FxHashMap<Node, ExprId>,
    pub(super) symbol_names: Vec<String>,
    /// Distinct free-symbol sets; set 0 is empty.
    symsets: Vec<SymSet>,
    symset_ids: FxHashMap<SymSet, u32>,
    /// For each node, the index of its free-symbol set in `symsets`.
    node_symset: Vec<u32>,
    /// The memo of `diff`, kept across calls so that repeated derivatives are cheap.
    pub(super) diff_memo: FxHashMap<(ExprId, SymId), ExprId>,
    /// For a sum of many terms, the positions of its terms by the symbols they mention, made
    /// on first use by `diff`: the derivative of a sum of n terms, each in a few of n
    /// coordinates, then costs its few terms, not n, and all n derivatives O(n), not O(n²).
    pub(super) term_index: FxHashMap<ExprId, FxHashMap<SymId, Box<[u32]>>>,
    pub(super) zero: ExprId,
    pub(super) one: ExprId,
    pub(super) minus_one: ExprId,
}

impl Default for ExprPool {
    fn default() -> Self {
        Self::new()
    }
}

impl ExprPool {
    /// An empty pool (holding only the constants 0, 1 and -1).
    pub fn new() -> Self {
        let mut symset_ids = FxHashMap::default();
        symset_ids.insert(SymSet::Sparse(Box::from([])), 0);
        let mut pool = ExprPool {
            nodes: Vec::new(),
            interned: FxHashMap::default(),
            symbol_names: Vec::new(),
            symsets: vec![SymSet::Sparse(Box::from([]))],
            symset_ids,
            node_symset: Vec::new(),
            diff_memo: FxHashMap::default(),
            term_index: FxHashMap::default(),
            zero: ExprId(0),
            one: ExprId(0),
            minus_one: ExprId(0),
        };
        pool.zero = pool.intern(Node::Rational(Rational::ZERO));
        pool.one = pool.intern(Node::Rational(Rational::ONE));
        pool.minus_one = pool.intern(Node::Rational(-Rational::ONE));
        pool
    }

    /// The node behind `e`.
    pub fn node(&self, e: ExprId) -> &Node {
        &self.nodes[e.index()]
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Always false: a pool holds at least the constants 0, 1 and -1.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// A fresh symbol on every call; names are for printing only and need not be unique.
    pub fn new_symbol(&mut self, name: &str) -> SymId {
        let id = SymId(u32::try_from(self.symbol_names.len()).expect("fewer than 2^32 symbols"));
        self.symbol_names.push(name.to_owned());
        id
    }

    /// The name given to `s` at creation.
    pub fn symbol_name(&self, s: SymId) -> &str {
        &self.symbol_names[s.index()]
    }

    /// The number of symbols created so far.
    pub fn n_symbols(&self) -> usize {
        self.symbol_names.len()
    }

    /// Every symbol, in creation order (ascending index).
    pub fn symbols(&self) -> impl Iterator<Item = SymId> + use<> {
        (0..self.symbol_names.len() as u32).map(SymId)
    }

    /// The expression consisting of the symbol `s`.
    pub fn sym(&mut self, s: SymId) -> ExprId {
        debug_assert!(
            s.index() < self.symbol_names.len(),
            "{s:?} is not of this pool"
        );
        self.intern(Node::Sym(s))
    }

    /// The integer `n`.
    pub fn int(&mut self, n: i64) -> ExprId {
        match Rational::integer(n) {
            Some(r) => self.intern(Node::Rational(r)),
            None => self.float(n as f64),
        }
    }

    /// The exact rational `num/den` (`den != 0`); a part that does not fit makes it a float.
    pub fn rational(&mut self, num: i64, den: i64) -> ExprId {
        debug_assert!(den != 0, "rational with zero denominator");
        match Rational::new(num, den) {
            Some(r) => self.intern(Node::Rational(r)),
            None => self.float(num as f64 / den as f64),
        }
    }

    /// A float constant.
    /// A float equal to an integer of magnitude at most 2⁵³ becomes that exact integer, so
    /// `float(2.0) == int(2)`; other values become [`Node::Float`].
    pub fn float(&mut self, x: f64) -> ExprId {
        debug_assert!(x.is_finite(), "float constant {x} is not finite");
        self.number(Num::from_f64(x))
    }

    /// The constant π.
    pub fn pi(&mut self) -> ExprId {
        self.intern(Node::Pi)
    }

    /// The constant 0.
    pub fn zero(&mut self) -> ExprId {
        self.zero
    }

    /// The constant 1.
    pub fn one(&mut self) -> ExprId {
        self.one
    }

    /// Whether `e` is the number 0.
    pub fn is_zero(&self, e: ExprId) -> bool {
        e == self.zero
    }

    /// The exact value of `e` if it is a rational number.
    pub fn as_rational(&self, e: ExprId) -> Option<Rational> {
        match self.node(e) {
            Node::Rational(r) => Some(*r),
            _ => None,
        }
    }

    /// Whether `e` is free of symbols (a number, π, or an expression of them).
    pub fn is_constant(&self, e: ExprId) -> bool {
        self.node_symset[e.index()] == 0
    }

    /// The free-symbol set of `e`.
    fn symset(&self, e: ExprId) -> &SymSet {
        &self.symsets[self.node_symset[e.index()] as usize]
    }

    /// Whether `s` occurs in `e`; O(1), from the per-node symbol sets.
    pub fn depends_on(&self, e: ExprId, s: SymId) -> bool {
        match self.symset(e) {
            SymSet::Sparse(list) => list.contains(&s.0),
            SymSet::Dense(set) => {
                let word = s.index() / 64;
                word < set.len() && (set[word] >> (s.index() % 64)) & 1 == 1
            }
        }
    }

    /// The symbols occurring in `e`.
    pub fn free_symbols(&self, e: ExprId) -> BTreeSet<SymId> {
        self.symbols_in(e).collect()
    }

    /// The symbols occurring in `e`, in ascending order: as many steps as symbols for an
    /// expression of a few symbols, a 64th of the symbols up to the largest for more.
    pub fn symbols_in(&self, e: ExprId) -> impl Iterator<Item = SymId> + '_ {
        match self.symset(e) {
            SymSet::Sparse(list) => Symbols {
                sparse: list.iter(),
                dense: &[],
                word: 0,
                bits: 0,
            },
            SymSet::Dense(set) => Symbols {
                sparse: [].iter(),
                dense: set,
                word: 0,
                bits: set.first().copied().unwrap_or(0),
            },
        }
    }

    /// Whether `e` contains any symbol of the bit set `keys`.
    pub(super) fn mentions_any(&self, e: ExprId, keys: &[u64]) -> bool {
        match self.symset(e) {
            SymSet::Sparse(list) => list.iter().any(|&s| {
                keys.get(s as usize / 64)
                    .is_some_and(|w| (w >> (s % 64)) & 1 == 1)
            }),
            SymSet::Dense(set) => set.iter().zip(keys).any(|(a, b)| a & b != 0),
        }
    }

    /// The numeric value of a number node.
    pub(crate) fn as_num(&self, e: ExprId) -> Option<Num> {
        match self.node(e) {
            Node::Rational(r) => Some(Num::Rat(*r)),
            Node::Float(x) => Some(Num::Float(x.value())),
            _ => None,
        }
    }

    /// The node of a numeric value.
    pub(crate) fn number(&mut self, n: Num) -> ExprId {
        match n {
            Num::Rat(r) => self.intern(Node::Rational(r)),
            Num::Float(x) => self.intern(Node::Float(FloatBits::new(x))),
        }
    }

    /// Inserts `node` unless an equal node exists; the caller guarantees canonical form.
    pub(super) fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.interned.get(&node) {
            return id;
        }
        let id = ExprId(u32::try_from(self.nodes.len()).expect("fewer than 2^32 nodes"));
        debug_assert!(
            node.children().all(|c| c < id),
            "children must be interned before their parent: {node:?}"
        );
        let symset = self.symset_of(&node);
        self.node_symset.push(symset);
        self.nodes.push(node.clone());
        self.interned.insert(node, id);
        id
    }

    fn symset_of(&mut self, node: &Node) -> u32 {
        let set = match node {
            Node::Sym(s) => SymSet::Sparse(Box::from([s.0])),
            _ => {
                // Most parents share their children's set; only take the union when they differ.
                let mut sets = node.children().map(|c| self.node_symset[c.index()]);
                let Some(first) = sets.next() else { return 0 };
                if sets.all(|s| s == first) {
                    return first;
                }
                // Children of few symbols each: merge their lists.
                let mut symbols: Vec<u32> = Vec::new();
                let mut dense = false;
                for c in node.children() {
                    match self.symset(c) {
                        SymSet::Sparse(list) => symbols.extend_from_slice(list),
                        SymSet::Dense(_) => {
                            dense = true;
                            break;
                        }
                    }
                }
                if !dense {
                    symbols.sort_unstable();
                    symbols.dedup();
                }
                if !dense && symbols.len() <= SPARSE_SYMBOLS {
                    SymSet::Sparse(symbols.into_boxed_slice())
                } else {
                    let mut bits: Vec<u64> = Vec::new();
                    for c in node.children() {
                        match self.symset(c) {
                            SymSet::Sparse(list) => {
                                for &s in list.iter() {
                                    let word = s as usize / 64;
                                    if bits.len() <= word {
                                        bits.resize(word + 1, 0);
                                    }
                                    bits[word] |= 1 << (s % 64);
                                }
                            }
                            SymSet::Dense(set) => {
                                if bits.len() < set.len() {
                                    bits.resize(set.len(), 0);
                                }
                                for (b, s) in bits.iter_mut().zip(set.iter()) {
                                    *b |= s;
                                }
                            }
                        }
                    }
                    while bits.last() == Some(&0) {
                        bits.pop();
                    }
                    SymSet::Dense(bits.into_boxed_slice())
                }
            }
        };
        if let Some(&id) = self.symset_ids.get(&set) {
            return id;
        }
        let id = u32::try_from(self.symsets.len()).expect("fewer than 2^32 symbol sets");
        self.symsets.push(set.clone());
        self.symset_ids.insert(set, id);
        id
    }
}
