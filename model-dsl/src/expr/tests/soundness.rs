//! Soundness of the canonical form: product merging settles and never loses a factor, and the
//! rewrites that hold only on a domain are applied only where the docs say
//! (`expr` module doc, "What the simplifier assumes" in `docs/language.md`).

use crate::expr::{ExprId, ExprPool, Node, SymId};

/// `M_0, …, M_{n-1}` with `M_k = y_k·M_{k+1}^(1/2)` and `M_{n-1} = y_{n-1}`, and the symbols.
fn nested_roots(pool: &mut ExprPool, n: usize) -> (Vec<ExprId>, Vec<SymId>) {
    let ys: Vec<SymId> = (0..n).map(|k| pool.new_symbol(&format!("y{k}"))).collect();
    let mut m = pool.sym(ys[n - 1]);
    let mut ms = vec![m];
    for k in (0..n - 1).rev() {
        let root = pool.sqrt(m);
        let y = pool.sym(ys[k]);
        m = pool.mul(y, root);
        ms.push(m);
    }
    ms.reverse();
    (ms, ys)
}

/// `M_0^(1/2)·M_0^(1/2)·M_1^(1/2)⋯M_{n-1}^(1/2)`: merging the two roots of `M_0` exposes
/// `M_1^(1/2)`, which merges with the other in the next round, and so on: n rounds.
fn chain_factors(pool: &mut ExprPool, n: usize) -> (Vec<ExprId>, Vec<SymId>) {
    let (ms, ys) = nested_roots(pool, n);
    let mut factors = vec![pool.sqrt(ms[0])];
    factors.extend(ms.iter().map(|&m| pool.sqrt(m)));
    (factors, ys)
}

/// The product of the factors' values, each evaluated on its own (not merged).
fn plain_product(pool: &ExprPool, factors: &[ExprId], at: &[f64]) -> f64 {
    factors.iter().map(|&f| pool.eval(f, at)).product()
}

#[test]
fn product_merging_runs_as_many_rounds_as_the_powers_nest() {
    // 100 rounds: beyond the former cap of 64, where a release build dropped the factors still
    // waiting to merge (and a debug build failed an assertion).
    let mut pool = ExprPool::new();
    let (factors, ys) = chain_factors(&mut pool, 100);
    let product = pool.product(&factors);
    let ys: Vec<ExprId> = ys.iter().map(|&y| pool.sym(y)).collect();
    let expected = pool.product(&ys);
    assert!(matches!(pool.node(expected), Node::Mul(fs) if fs.len() == 100));
    assert_eq!(product, expected, "{}", pool.display(product));
    assert_eq!(pool.rebuild(product), product);
    let at: Vec<f64> = (0..100).map(|k| 1.0 + 0.01 * k as f64).collect();
    let (merged, plain) = (pool.eval(product, &at), plain_product(&pool, &factors, &at));
    assert!(
        (merged - plain).abs() <= 1e-12 * plain.abs(),
        "{merged} vs {plain}"
    );
}

#[test]
fn a_product_cut_short_keeps_every_factor() {
    // The safety net: with the rounds bounded below what the chain needs, the factors left to
    // merge stay in the product, which is less canonical but has the same value.
    let mut pool = ExprPool::new();
    let (factors, _) = chain_factors(&mut pool, 12);
    let canonical = pool.product(&factors);
    let at: Vec<f64> = (0..12).map(|k| 0.5 + 0.1 * k as f64).collect();
    let plain = plain_product(&pool, &factors, &at);
    for rounds in 0..12 {
        let cut = pool.product_within(&factors, rounds);
        assert_ne!(cut, canonical, "{rounds} rounds do not settle 12 levels");
        let value = pool.eval(cut, &at);
        assert!(
            (value - plain).abs() <= 1e-12 * plain.abs(),
            "{rounds} rounds: {} = {value}, the factors give {plain}",
            pool.display(cut)
        );
        // Still a product in canonical order: coefficient first (none here), bases sorted.
        let Node::Mul(fs) = pool.node(cut) else {
            panic!("a product")
        };
        assert!(fs.len() >= 2);
    }
    assert_eq!(pool.product_within(&factors, 12), canonical);
}
