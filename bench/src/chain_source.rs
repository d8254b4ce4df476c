//! The model file of the chain of n masses (`crate::chain`), in a module of its own because
//! `build.rs` compiles chains too and includes this file: it depends on nothing but `std`.

/// The model file of the chain of `n` masses: an indexed family of coordinates and sums, ten
/// lines whatever n.
pub fn chain_source(n: usize) -> String {
    format!(
        "model chain_{n} \"a chain of {n} masses and springs\"\n\
         let N = {n}\n\
         param m = 1 [kg] \"each mass\"\n\
         param k = 1e4 [N/m] \"each spring\"\n\
         param c = 0.5 [N*s/m] \"each damper\"\n\
         param F0 = 1 [N] \"drive amplitude at the free end\"\n\
         param w = 10 [rad/s] \"drive frequency\"\n\
         coord x[1 .. N] [m] = 0 \"position of a mass\"\n\
         kinetic = sum(i in 1 .. N, m/2*der(x[i])^2)\n\
         potential = k/2*x[1]^2 + sum(i in 1 .. N-1, k/2*(x[i+1] - x[i])^2)\n\
         dissipation = c/2*der(x[1])^2 + sum(i in 1 .. N-1, c/2*(der(x[i+1]) - der(x[i]))^2)\n\
         force x[N] = F0*sin(w*t)\n\
         output tip = x[N] \"position of the free end\"\n"
    )
}
