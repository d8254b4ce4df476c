//! Compiling a folder of model files for a build script (to be completed when the front end
//! lands on main).
