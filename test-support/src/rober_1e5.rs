// Generated once by a throwaway script (scipy `solve_ivp`, Radau, rtol 1e-13,
// atol (1e-30, 1e-36, 1e-30), analytic Jacobian); LSODA and BDF at the same tolerances agree
// to 1e-11 relative in every component.
const ROBER_1E5_VALUES: [f64; 3] = [0.017865921142099877, 7.274751468436507e-08, 0.982134006110383];
