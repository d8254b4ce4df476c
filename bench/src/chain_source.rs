//! The model file of the chain of n masses (`crate::chain`), in a module of its own because
//! `build.rs` compiles chains too and includes this file: it depends on nothing but `std`.

use std::fmt::Write as _;

/// The model file of the chain of `n` masses.
pub fn chain_source(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model chain_{n} \"a chain of {n} masses and springs\"");
    s.push_str(
        "param m = 1 [kg] \"each mass\"\n\
         param k = 1e4 [N/m] \"each spring\"\n\
         param c = 0.5 [N*s/m] \"each damper\"\n\
         param F0 = 1 [N] \"drive amplitude at the free end\"\n\
         param w = 10 [rad/s] \"drive frequency\"\n",
    );
    for i in 1..=n {
        let _ = writeln!(s, "coord x_{i} [m] = 0 \"position of mass {i}\"");
    }
    let terms = |f: &dyn Fn(usize) -> String, range: std::ops::RangeInclusive<usize>| {
        range.map(f).collect::<Vec<_>>().join("\n    + ")
    };
    let _ = writeln!(
        s,
        "kinetic = {}",
        terms(&|i| format!("m/2*der(x_{i})^2"), 1..=n)
    );
    let _ = writeln!(
        s,
        "potential = k/2*x_1^2{}",
        (1..n)
            .map(|i| format!("\n    + k/2*(x_{} - x_{i})^2", i + 1))
            .collect::<String>()
    );
    let _ = writeln!(
        s,
        "dissipation = c/2*der(x_1)^2{}",
        (1..n)
            .map(|i| format!("\n    + c/2*(der(x_{}) - der(x_{i}))^2", i + 1))
            .collect::<String>()
    );
    let _ = writeln!(s, "force x_{n} = F0*sin(w*t)");
    let _ = writeln!(s, "output tip = x_{n} \"position of the free end\"");
    s
}
