//! The accuracy study: errors fall as 1/√N, and against the exact NDF-only prediction the
//! measured error matches the reported standard error.

mod common;

use microsurf::run::accuracy::study;

#[test]
fn error_falls_as_one_over_root_n_and_matches_the_exact_reference() {
    // Seed 7; 16k points, NDF-only (exact reference), 9 × 36 bins, 200 000 rays at most.
    let s = common::scene(
        common::spec(0.3, 16384),
        common::effects(false, false, 1),
        &[35.0],
        200_000,
        (9, 36),
    );
    let rows = study(&s, 5, 0).unwrap();
    assert_eq!(rows.len(), 5);
    assert!(rows.iter().all(|r| r.reference == "exact"));
    for w in rows.windows(2) {
        // Doubling the rays divides the error by √2 (the estimate of σ itself is noisy at the
        // 1 % level with hundreds of busy bins).
        let ratio = w[0].rel_stderr / w[1].rel_stderr;
        assert!((ratio / 2f64.sqrt() - 1.0).abs() < 0.05, "ratio {ratio}");
        assert!(w[1].rays == 2 * w[0].rays);
    }
    for r in &rows {
        // The RMS deviation from the exact table is the standard error up to its own spread
        // (a χ²-like average over hundreds of bins: well within ±30 %).
        let q = r.ref_error.unwrap() / r.rel_stderr;
        assert!(
            (0.7..1.3).contains(&q),
            "rays {}: error {} vs stderr {}",
            r.rays,
            r.ref_error.unwrap(),
            r.rel_stderr
        );
    }
}
