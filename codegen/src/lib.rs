//! `codegen`: derived system → Rust source (placeholder).
