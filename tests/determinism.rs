//! Same seed, any thread count: byte-identical table.csv and identical counters.

mod common;

use microsurf::io::csv::write_table_csv;
use microsurf::run::pipeline::{RunOptions, run};
use microsurf::scene::Fresnel;

#[test]
fn one_two_and_four_threads_give_identical_tables() {
    let mut s = common::parts(
        common::spec(0.5, 8192),
        common::effects(true, true, 16),
        &[20.0, 70.0],
        50_000,
        (18, 36),
    );
    s.material.fresnel = Fresnel::Conductor {
        preset: None,
        eta: vec![0.14, 0.37, 1.44],
        k: vec![3.98, 2.38, 1.6],
    };
    let s = s.validate().unwrap();
    let mut outs = Vec::new();
    for threads in [1, 2, 4] {
        let microsurf::RunOutput { report: r, mesh: _ } = run(
            &s,
            &RunOptions {
                threads: Some(threads),
            },
        )
        .unwrap();
        let mut csv = Vec::new();
        write_table_csv(&r, &mut csv).unwrap();
        let counters: Vec<_> = r
            .incidents
            .iter()
            .map(|i| (i.tally.counters, i.segments, i.tally.by_bounce.clone()))
            .collect();
        outs.push((csv, counters));
    }
    assert!(outs[0].0.len() > 10_000);
    for o in &outs[1..] {
        assert!(o.0 == outs[0].0, "table.csv differs between thread counts");
        assert_eq!(o.1, outs[0].1);
    }
}
