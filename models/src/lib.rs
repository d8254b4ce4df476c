//! The built-in models and the registry (placeholder).
