//! examples/library.rs runs (its assertions are part of it: the albedo of a lossless surface
//! in (0.5, 1], the mirror bin within 5 standard errors and 5 % of the Smith model, the fitted α
//! within 0.05 of the measured one).

#[path = "../examples/library.rs"]
mod library;

#[test]
fn the_library_example_runs() {
    library::main().unwrap();
}
