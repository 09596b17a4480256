//! # herd-workspace-tests — checks that span the whole workspace
//!
//! This package owns the tests that no single crate can hold: `tidy.rs` (the architecture
//! kept true: crate headers, `ARCHITECTURE.md` sections, the declared dependency graph and
//! the dependency invariants) and, later, end-to-end smoke tests of the command line.
//!
//! The library itself is empty on purpose; the tests live in the files beside this one. It may
//! depend on any herd crate (as a dev-dependency), and no crate may depend on it.
//!
//! Limitations: tidy reads manifests and Markdown, not the code, so an edge created by some
//! other means (a `#[path]` include, a copied module) goes unnoticed.
