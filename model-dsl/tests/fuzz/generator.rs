//! A generator of random well-formed models: parameters, coordinates, charges, a field with a
//! basis, an indexed family with sums, energies, dissipation, forces, voltages, states with
//! equations, algebraics, lets and outputs, with correct units most of the time and a deliberate unit error sometimes.
//!
//! The generator reads its random choices from a *choice tape* (a vector of integers that
//! proptest generates and shrinks, as Hypothesis does): a smaller choice is always the
//! simpler option, and an exhausted tape reads as zeros, so shrinking the tape shrinks the
//! model. Every model is bounded (at most three coordinates, two charges, one field of three
//! modes, two states, expressions of depth three), so that each case takes milliseconds.
//!
//! The generator knows which of its models are wrong: a model whose statements all have
//! consistent units must compile, one with a deliberate error must not.

/// A generated model's text and whether its units are meant to be consistent.
#[derive(Debug)]
pub(crate) struct Generated {
    pub(crate) text: String,
    /// `Some(true)`: every unit is consistent (or waived), so the model must compile;
    /// `Some(false)`: a deliberate error that `check` must report; `None`: an error in an
    /// output or a `let`, whose unit is inferred, so that it may or may not be one.
    pub(crate) consistent: Option<bool>,
}

/// The kind of a mechanical coordinate, which fixes the units of everything attached to it.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Linear,
    Angular,
}

struct Coord {
    name: String,
    kind: Kind,
    /// A parameter of the coordinate's unit (a length or 1 rad) to make it dimensionless.
    scale: String,
    /// A parameter of the coordinate's velocity unit.
    speed: String,
}

struct Gen<'a> {
    tape: &'a [u32],
    at: usize,
    params: Vec<String>,
    declared: std::collections::BTreeSet<String>,
    lines: Vec<String>,
    consistent: Option<bool>,
    /// Whether the statement being built has a deliberate error at its top level (a wrong
    /// coefficient), which `allow units` may waive.
    top_wrong: bool,
    /// Whether the statement being built has a deliberate error inside (an argument of a
    /// function or a sum), which nothing waives.
    inner_wrong: bool,
    coords: Vec<Coord>,
    omega: String,
    /// Whether leaves must not be rates (inside an energy's factor, which must keep the energy
    /// quadratic in the rates).
    positions_only: bool,
}

impl Gen<'_> {
    /// A choice in `0..n`; zero once the tape is exhausted.
    fn pick(&mut self, n: usize) -> usize {
        let v = self.tape.get(self.at).copied().unwrap_or(0) as usize;
        self.at += 1;
        v % n.max(1)
    }

    /// True with probability `1/n` (false on an exhausted tape).
    fn one_in(&mut self, n: usize) -> bool {
        self.pick(n) == n - 1
    }

    /// Declares the parameter `name` once and returns its name.
    fn param(&mut self, name: &str, unit: &str) -> String {
        if self.declared.insert(name.to_string()) {
            let value = ["1", "0.5", "2.5", "1e-3", "20", "0.1"][self.pick(6)];
            let unit = if unit == "1" && self.one_in(2) {
                String::new()
            } else {
                format!(" [{unit}]")
            };
            self.params
                .push(format!("param {name} = {value}{unit} \"generated {name}\""));
        }
        name.to_string()
    }

    /// `right`, or sometimes the parameter `wrong` of a different unit (a top-level error).
    fn coefficient(&mut self, right: String, wrong: (&str, &str)) -> String {
        if self.one_in(30) {
            self.top_wrong = true;
            self.param(wrong.0, wrong.1)
        } else {
            right
        }
    }

    /// Ends a statement: a top-level error is waived with `allow units` sometimes.
    fn statement(&mut self, text: String) {
        let mut text = text;
        if self.top_wrong && self.one_in(3) && !self.inner_wrong {
            text.push_str(" allow units \"generated\"");
        } else if self.top_wrong || self.inner_wrong {
            self.consistent = Some(false);
        }
        self.top_wrong = false;
        self.inner_wrong = false;
        self.lines.push(text);
    }

    /// A dimensionless leaf.
    fn leaf(&mut self) -> String {
        let n = self.coords.len();
        let which = self.pick(8);
        let c = self.pick(n);
        let (name, kind, scale, speed) = {
            let c = &self.coords[c];
            (c.name.clone(), c.kind, c.scale.clone(), c.speed.clone())
        };
        match which {
            0 => ["2", "0.5", "1e-3", "3", "1/3"][self.pick(5)].to_string(),
            1 | 2 => match kind {
                Kind::Linear => format!("{name}/{scale}"),
                Kind::Angular => name,
            },
            3 if !self.positions_only => format!("der({name})/{speed}"),
            3 => "1/2".to_string(),
            4 => format!("t*{}", self.omega),
            5 => "pi".to_string(),
            6 => self.param("eps", "1"),
            _ => {
                // A deliberate error: a quantity with a unit where a number is needed.
                if kind == Kind::Linear && self.one_in(10) {
                    self.inner_wrong = true;
                    name
                } else {
                    "1".to_string()
                }
            }
        }
    }

    /// A dimensionless expression of depth at most `depth`, finite wherever its leaves are.
    fn dimless(&mut self, depth: u32) -> String {
        if depth == 0 || self.pick(3) == 0 {
            return self.leaf();
        }
        let d = depth - 1;
        match self.pick(22) {
            0 => format!("{} + {}", self.dimless(d), self.dimless(d)),
            1 => format!("{} - {}", self.dimless(d), self.dimless(d)),
            2 => format!("({})*({})", self.dimless(d), self.dimless(d)),
            3 => format!("({})/(1 + ({})^2)", self.dimless(d), self.dimless(d)),
            4 => format!(
                "({})^{}",
                self.dimless(d),
                ["2", "3", "-2", "(1/2)"][self.pick(4)]
            ),
            5 => format!("sin({})", self.dimless(d)),
            6 => format!("cos({})", self.dimless(d)),
            7 => format!("tanh({})", self.dimless(d)),
            8 => format!("exp(tanh({}))", self.dimless(d)),
            9 => format!("abs({})", self.dimless(d)),
            10 => format!("min({}, {})", self.dimless(d), self.dimless(d)),
            11 => format!("max({}, {})", self.dimless(d), self.dimless(d)),
            12 => format!("smooth_sign({}, 0.1)", self.dimless(d)),
            13 => format!("sqrt(1 + ({})^2)", self.dimless(d)),
            14 => format!("ln(1 + ({})^2)", self.dimless(d)),
            15 => format!("atan({})", self.dimless(d)),
            16 => format!("atan2({}, 2 + cos({}))", self.dimless(d), self.dimless(d)),
            17 => format!("asin(tanh({})/2)", self.dimless(d)),
            18 => format!("acos(tanh({})/2)", self.dimless(d)),
            19 => format!("sinh(tanh({}))", self.dimless(d)),
            20 => format!("cosh(tanh({}))", self.dimless(d)),
            _ => format!("-({})", self.dimless(d)),
        }
    }

    /// A positive dimensionless factor `(2 + cos(...))` (keeps a mass matrix positive definite),
    /// or nothing.
    fn factor(&mut self) -> String {
        if self.one_in(4) {
            self.positions_only = true;
            let f = format!("*(2 + cos({}))", self.dimless(2));
            self.positions_only = false;
            f
        } else {
            String::new()
        }
    }

    fn coord(&mut self, i: usize) {
        let kind = if self.one_in(2) {
            Kind::Angular
        } else {
            Kind::Linear
        };
        let name = match (kind, self.pick(3)) {
            (Kind::Linear, _) => format!("x{i}"),
            (Kind::Angular, 0) => format!("θ{i}"),
            (Kind::Angular, _) => format!("phi{i}"),
        };
        let (unit, scale, speed) = match kind {
            Kind::Linear => ("m", self.param(&format!("r{i}"), "m"), "m/s"),
            Kind::Angular => ("rad", "1".to_string(), "rad/s"),
        };
        let speed = self.param(&format!("v{i}"), speed);
        let init = ["", " = 0.01", " = 0"][self.pick(3)];
        let init = if init == " = 0.01" && kind == Kind::Linear {
            format!(" = {scale}")
        } else {
            init.to_string()
        };
        self.lines
            .push(format!("coord {name} [{unit}]{init} \"coordinate {i}\""));
        if self.one_in(4) {
            self.lines.push(format!("initial der({name}) = 0.5"));
        }
        self.coords.push(Coord {
            name,
            kind,
            scale,
            speed,
        });
    }

    /// The energies, dissipation and force of mechanical coordinate `i`.
    fn mechanics(&mut self, i: usize) {
        let (name, kind, scale, speed) = {
            let c = &self.coords[i];
            (c.name.clone(), c.kind, c.scale.clone(), c.speed.clone())
        };
        let (mass_u, stiff_u, damp_u, force_u) = match kind {
            Kind::Linear => ("kg", "N/m", "N*s/m", "N"),
            Kind::Angular => ("kg*m^2", "N*m/rad", "N*m*s/rad", "N*m"),
        };
        let m = self.param(&format!("m{i}"), mass_u);
        let m = self.coefficient(m, ("wrong_mass", "N"));
        let f = self.factor();
        self.statement(format!("kinetic = 1/2*{m}*der({name})^2{f}"));
        let k = self.param(&format!("k{i}"), stiff_u);
        let k = self.coefficient(k, ("wrong_stiffness", "kg"));
        match self.pick(4) {
            0 => self.statement(format!("potential = 1/2*{k}*({name} - 0)^2")),
            1 => self.statement(format!(
                "potential = {k}*{scale}^2*(1 - cos({name}/{scale}))"
            )),
            2 => self.statement(format!(
                "potential = 1/4*{k}/{scale}^2*{name}^4 + 1/2*{k}*{name}^2"
            )),
            _ => {
                let f = self.factor();
                self.statement(format!("potential = 1/2*{k}*{name}^2{f}"));
            }
        }
        if self.pick(3) > 0 {
            let c = self.param(&format!("c{i}"), damp_u);
            let c = self.coefficient(c, ("wrong_damping", "kg/s^2"));
            let extra = if self.one_in(3) {
                format!("*(1 + tanh(der({name})/{speed})^2)")
            } else {
                String::new()
            };
            self.statement(format!("dissipation = 1/2*{c}*der({name})^2{extra}"));
        }
        if self.pick(2) == 1 {
            let f0 = self.param(&format!("F{i}"), force_u);
            let f0 = self.coefficient(f0, ("wrong_force", "kg"));
            let shape = match self.pick(5) {
                0 => format!("sin({}*t)", self.omega),
                1 => format!("-smooth_sign(der({name}), {speed})"),
                2 => format!("min(1, t*{})", self.omega),
                3 => format!("max(0, {})", self.dimless(2)),
                _ => format!("({})", self.dimless(3)),
            };
            self.statement(format!("force {name} = {f0}*{shape}"));
        }
    }

    fn charge(&mut self, j: usize) {
        let q = format!("q{j}");
        self.lines.push(format!("charge {q} = 0 \"charge {j}\""));
        let l = self.param(&format!("L{j}"), "H");
        let l = self.coefficient(l, ("wrong_inductance", "Ohm"));
        let modulation = if !self.coords.is_empty() && self.one_in(3) {
            let c = self.pick(self.coords.len());
            let s = self.coords[c].scale.clone();
            let n = self.coords[c].name.clone();
            match self.coords[c].kind {
                Kind::Linear => format!("/(1 + ({n}/{s})^2)"),
                Kind::Angular => format!("*(2 + cos({n}))"),
            }
        } else {
            String::new()
        };
        self.statement(format!("magnetic = 1/2*{l}*der({q})^2{modulation}"));
        if !self.coords.is_empty() && self.one_in(2) {
            let c = self.pick(self.coords.len());
            let psi = self.param(&format!("psi{j}"), "Wb");
            let arg = match self.coords[c].kind {
                Kind::Linear => format!("{}/{}", self.coords[c].name, self.coords[c].scale),
                Kind::Angular => self.coords[c].name.clone(),
            };
            self.statement(format!("magnetic = {psi}*der({q})*sin({arg})"));
        }
        if self.one_in(2) {
            let c = self.param(&format!("C{j}"), "F");
            self.statement(format!("electric = {q}^2/(2*{c})"));
        }
        let r = self.param(&format!("R{j}"), "Ohm");
        let r = self.coefficient(r, ("wrong_resistance", "H"));
        self.statement(format!("dissipation = 1/2*{r}*der({q})^2"));
        let u = self.param(&format!("U{j}"), "V");
        let u = self.coefficient(u, ("wrong_voltage", "A"));
        let shape = match self.pick(3) {
            0 => String::new(),
            1 => format!("*cos({}*t)", self.omega),
            _ => format!("*tanh({})", self.dimless(2)),
        };
        self.statement(format!("voltage {q} = {u}{shape}"));
    }

    fn field(&mut self) {
        let len = self.param("Lf", "m");
        let basis = ["cantilever", "polynomial", "jacobi"][self.pick(3)];
        let modes = 1 + self.pick(3);
        self.lines.push(format!(
            "field w(s in 0 .. {len}) [m] basis {basis} modes {modes} \"a beam\""
        ));
        let rho_a = self.param("rhoA", "kg/m");
        let weight = if self.one_in(3) {
            format!("(1 + s/{len})*")
        } else {
            String::new()
        };
        self.statement(format!(
            "kinetic = 1/2*integral({weight}{rho_a}*der(w)^2, s)"
        ));
        let ei = self.param("EI", "N*m^2");
        let ei = self.coefficient(ei, ("wrong_ei", "kg/m"));
        self.statement(format!("potential = 1/2*integral({ei}*dx(w, 2)^2, s)"));
        if self.one_in(2) {
            let c = self.param("cA", "N*s/m^2");
            self.statement(format!(
                "dissipation = 1/2*integral({c}*der(w)^2, s = 0 .. {len})"
            ));
        }
        if self.one_in(2) {
            let me = self.param("m_e", "kg");
            self.statement(format!("kinetic = 1/2*{me}*der(w)({len})^2"));
        }
        let linear: Vec<String> = self
            .coords
            .iter()
            .filter(|c| c.kind == Kind::Linear)
            .map(|c| c.name.clone())
            .collect();
        if !linear.is_empty() && self.one_in(2) {
            let x = linear[self.pick(linear.len())].clone();
            let kc = self.param("kc", "N/m");
            self.statement(format!("potential = 1/2*{kc}*(w({len}) - {x})^2"));
        }
        if self.one_in(4) {
            self.lines
                .push(format!("variants modes = 1 .. {}", modes + 1));
        }
    }

    /// An indexed family of masses on springs, written with sums; a tenth of the time one
    /// sum reaches past the last member (an index out of range, which `check` must report).
    fn chain(&mut self) {
        let n = 1 + self.pick(4);
        self.lines.push(format!("let n_y = {n}"));
        let init = if self.one_in(2) {
            let r = self.param("ry", "m");
            format!(" = 0.001*i*{r}")
        } else {
            String::new()
        };
        self.lines
            .push(format!("coord y[i in 1 .. n_y] [m]{init} \"a chain\""));
        let m = self.param("my", "kg");
        let m = self.coefficient(m, ("wrong_mass", "N"));
        self.statement(format!("kinetic = sum(i in 1 .. n_y, 1/2*{m}*der(y[i])^2)"));
        let k = self.param("ky", "N/m");
        let k = self.coefficient(k, ("wrong_stiffness", "kg"));
        let last = if self.one_in(10) {
            self.inner_wrong = true;
            "n_y"
        } else {
            "n_y - 1"
        };
        self.statement(format!(
            "potential = 1/2*{k}*y[1]^2 + sum(i in 1 .. {last}, 1/2*{k}*(y[i+1] - y[i])^2)"
        ));
        if self.one_in(2) {
            let c = self.param("cy", "N*s/m");
            let c = self.coefficient(c, ("wrong_damping", "kg/s^2"));
            self.statement(format!(
                "dissipation = sum(i in 1 .. n_y, sum(j in i .. i, 1/2*{c}*der(y[j])^2))"
            ));
        }
        if self.one_in(3) {
            let f = self.param("Fy", "N");
            let f = self.coefficient(f, ("wrong_force", "kg"));
            self.statement(format!("force y[n_y] = {f}*sin({}*t)", self.omega));
        }
        if self.one_in(3) {
            self.lines.push("output y_tip = y[n_y]".to_string());
        }
    }

    fn extras(&mut self) {
        if self.one_in(3) {
            let tau = self.param("tau", "s");
            self.lines
                .push("state z [1] = 0 \"a filter state\"".to_string());
            let input = self.dimless(2);
            self.statement(format!("equation filter: der(z) = ({input} - z)/{tau}"));
            if self.one_in(2) {
                self.lines
                    .push("algebraic a [1] = 0.5 \"an algebraic unknown\"".to_string());
                let rhs = self.dimless(2);
                self.statement(format!("equation a + a^3/3 = {rhs}"));
            }
        }
    }

    /// Lets and outputs have inferred units: a dimensionful leaf in them is an error only
    /// where it meets a function or a sum, so it makes the expected outcome unknown.
    fn lets_and_outputs(&mut self) {
        for k in 0..self.pick(3) {
            let e = self.dimless(3);
            self.lines
                .push(format!("let g{k} = {e} \"a derived quantity\""));
            if self.one_in(2) {
                self.lines.push(format!("output out_g{k} = g{k}"));
            }
        }
        for k in 0..self.pick(3) {
            let e = self.dimless(3);
            self.lines.push(format!("output o{k} = {e} \"an output\""));
        }
        if self.inner_wrong && self.consistent == Some(true) {
            self.consistent = None;
        }
        self.inner_wrong = false;
    }
}

/// The model built from the choices on `tape`.
pub(crate) fn generate(tape: &[u32]) -> Generated {
    let mut g = Gen {
        tape,
        at: 0,
        params: Vec::new(),
        declared: Default::default(),
        lines: Vec::new(),
        consistent: Some(true),
        top_wrong: false,
        inner_wrong: false,
        coords: Vec::new(),
        omega: String::new(),
        positions_only: false,
    };
    g.omega = g.param("omega", "Hz");
    let n_coords = 1 + g.pick(3);
    for i in 0..n_coords {
        g.coord(i);
    }
    for i in 0..n_coords {
        g.mechanics(i);
    }
    for j in 0..g.pick(3) {
        g.charge(j);
    }
    if g.one_in(3) {
        g.field();
    }
    if g.one_in(3) {
        g.chain();
    }
    g.extras();
    g.lets_and_outputs();
    let mut text = String::from("model generated \"a generated model\"\n\n");
    for p in &g.params {
        text.push_str(p);
        text.push('\n');
    }
    text.push('\n');
    for l in &g.lines {
        text.push_str(l);
        text.push('\n');
    }
    Generated {
        text,
        consistent: g.consistent,
    }
}
