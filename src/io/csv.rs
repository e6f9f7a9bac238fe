//! table.csv: one row per incident direction × outgoing bin (θo row-major, then φo) × channel.
//!
//! `brdf` and `stderr` are in 1/sr, `rays` is the number of paths that left through the bin
//! (over every realization), `stderr_ray` (1/sr) the ray-only standard error. For one tile
//! `stderr` is ray-only too and the two columns are equal; for an ensemble `stderr` comes from
//! the spread between realizations (ray and tile noise) and `stderr_ray` leaves the tiles out.
//! Numbers are printed as the shortest decimal that reads back to the same f64; magnitudes
//! below 1e-5 or from 1e16 up use exponent notation (`1.5e-7`) instead of long runs of zeros.
//! Bin edges are exact multiples of 90°/θ-bins and 360°/φ-bins rounded to 1e-9 degree, so an
//! edge of 30° is printed `30`, never `29.999999999999996`.

use super::{check_channels, finite};
use crate::report::{IncidentTable, RunReport, RunTable};
use crate::table::ORDER_NAMES;
use crate::{Error, Result};
use std::borrow::Cow;
use std::io::Write;

const WHAT: &str = "table.csv";

/// The header line of table.csv (without the line break).
pub const HEADER: &str = "theta_i_deg,phi_i_deg,theta_o_min_deg,theta_o_max_deg,phi_o_min_deg,phi_o_max_deg,channel,brdf,stderr,rays,stderr_ray";

/// The header of table.csv written before the `stderr_ray` column existed (every such run is
/// one tile): read back with `stderr_ray` = `stderr`.
pub const HEADER_ONE_TILE: &str = "theta_i_deg,phi_i_deg,theta_o_min_deg,theta_o_max_deg,phi_o_min_deg,phi_o_max_deg,channel,brdf,stderr,rays";

/// Writes the table.csv of a fresh run to `w` (which should be buffered).
pub fn write_table_csv<W: Write>(report: &RunReport, w: &mut W) -> Result<()> {
    write_table(&RunTable::from_report(report), w)
}

/// The header line of orders.csv (without the line break).
pub const ORDERS_HEADER: &str = "theta_i_deg,phi_i_deg,theta_o_min_deg,theta_o_max_deg,phi_o_min_deg,phi_o_max_deg,order,channel,brdf,stderr,stderr_ray";

/// Writes table.csv of `table` to `w` (which should be buffered): a table read back from a run
/// directory writes the same bytes it was read from.
pub fn write_table<W: Write>(table: &RunTable, w: &mut W) -> Result<()> {
    check_channels(table, WHAT)?;
    writeln!(w, "{HEADER}").map_err(|e| Error::io("writing", WHAT, e))?;
    for r in &table.incidents {
        write_rows(table, r, None, WHAT, w)?;
    }
    Ok(())
}

/// Writes orders.csv of a table with scattering orders (`table.orders`) to `w`: per incident
/// direction, per order (`1`, `2`, `3+`), the rows of table.csv's bins and channels with
/// `brdf`, `stderr` and `stderr_ray` of the paths that left after that many bounces. The
/// three orders' `brdf` add up to table.csv's to rounding (each is its own sum of the same
/// paths' weights).
pub fn write_orders<W: Write>(table: &RunTable, w: &mut W) -> Result<()> {
    const WHAT: &str = "orders.csv";
    check_channels(table, WHAT)?;
    writeln!(w, "{ORDERS_HEADER}").map_err(|e| Error::io("writing", WHAT, e))?;
    for orders in &table.orders {
        for (r, name) in orders.iter().zip(ORDER_NAMES) {
            write_rows(table, r, Some(name), WHAT, w)?;
        }
    }
    Ok(())
}

/// The rows of one incident direction's table: table.csv's (`order` None, with `rays`) or
/// orders.csv's (the order's name after the bin edges, no `rays`).
fn write_rows<W: Write>(
    table: &RunTable,
    r: &IncidentTable,
    order: Option<&str>,
    what: &str,
    w: &mut W,
) -> Result<()> {
    let io = |e| Error::io("writing", what, e);
    let names: Vec<Cow<str>> = table
        .scene
        .material
        .channels
        .iter()
        .map(|c| field(c))
        .collect();
    let b = table.binning;
    let (theta_i, phi_i) = (r.incident.theta_i_deg, r.incident.phi_i_deg);
    let incident = format!(
        "{},{}",
        number(finite(theta_i, what, || "theta_i_deg".into())?),
        number(finite(phi_i, what, || "phi_i_deg".into())?)
    );
    let theta_edges: Vec<String> = (0..=b.theta_bins)
        .map(|i| edge(90.0, i, b.theta_bins))
        .collect();
    let phi_edges: Vec<String> = (0..=b.phi_bins)
        .map(|i| edge(360.0, i, b.phi_bins))
        .collect();
    let of = order.map_or(String::new(), |o| format!(" of order {o}"));
    for ti in 0..b.theta_bins {
        for pi in 0..b.phi_bins {
            let bin = ti * b.phi_bins + pi;
            for (c, name) in names.iter().enumerate() {
                let at = || {
                    format!(
                        "the bin ({ti}, {pi}) of channel {name}{of} at theta_i = {theta_i}°, phi_i = {phi_i}°"
                    )
                };
                let i = bin * names.len() + c;
                let f = finite(r.brdf[i], what, || format!("brdf of {}", at()))?;
                let se = finite(r.stderr[i], what, || format!("stderr of {}", at()))?;
                let se_ray = finite(r.stderr_ray[i], what, || format!("stderr_ray of {}", at()))?;
                let edges = format!(
                    "{},{},{},{}",
                    theta_edges[ti],
                    theta_edges[ti + 1],
                    phi_edges[pi],
                    phi_edges[pi + 1]
                );
                match order {
                    None => writeln!(
                        w,
                        "{incident},{edges},{name},{},{},{},{}",
                        number(f),
                        number(se),
                        r.rays[bin],
                        number(se_ray)
                    ),
                    Some(o) => writeln!(
                        w,
                        "{incident},{edges},{o},{name},{},{},{}",
                        number(f),
                        number(se),
                        number(se_ray)
                    ),
                }
                .map_err(io)?;
            }
        }
    }
    Ok(())
}

/// Shortest round-trip decimal of `x`; exponent notation outside [1e-5, 1e16).
pub(crate) fn number(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Edge `i` of `n` equal bins over [0, full] degrees, rounded to 1e-9 with trailing zeros trimmed.
fn edge(full: f64, i: usize, n: usize) -> String {
    let deg = full * i as f64 / n as f64;
    let s = format!("{deg:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A CSV field, quoted (RFC 4180) when it holds a comma, quote or line break.
fn field(s: &str) -> Cow<'_, str> {
    if s.contains([',', '"', '\n', '\r']) {
        Cow::Owned(format!("\"{}\"", s.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn table(report: &RunReport) -> String {
        let mut buf = Vec::new();
        write_table_csv(report, &mut buf).unwrap();
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn header_is_exact_and_there_is_a_row_per_incident_bin_and_channel() {
        let text = table(&crate::fixtures::io::report());
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some(
                "theta_i_deg,phi_i_deg,theta_o_min_deg,theta_o_max_deg,phi_o_min_deg,phi_o_max_deg,channel,brdf,stderr,rays,stderr_ray"
            )
        );
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 2 * 8 * 2);
        assert!(rows.iter().all(|r| r.split(',').count() == 11));
        assert!(text.ends_with('\n'));
    }

    #[test]
    fn rows_are_theta_major_then_phi_then_channel() {
        let text = table(&crate::fixtures::io::report());
        let rows: Vec<Vec<&str>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows[0][..7], ["30", "0", "0", "45", "0", "90", "r"]);
        assert_eq!(rows[1][..7], ["30", "0", "0", "45", "0", "90", "g"]);
        assert_eq!(rows[2][..7], ["30", "0", "0", "45", "90", "180", "r"]);
        assert_eq!(rows[15][..7], ["30", "0", "45", "90", "270", "360", "g"]);
        assert_eq!(rows[16][..7], ["60", "90", "0", "45", "0", "90", "r"]);
    }

    #[test]
    fn brdf_is_flux_fraction_over_projected_solid_angle() {
        let report = crate::fixtures::io::report();
        let text = table(&report);
        // Second incident, bin (1, 2) = index 6: θo in [45°, 90°], φo in [180°, 270°], channel g.
        let row: Vec<&str> = text
            .lines()
            .nth(1 + 16 + 6 * 2 + 1)
            .unwrap()
            .split(',')
            .collect();
        assert_eq!(row[..7], ["60", "90", "45", "90", "180", "270", "g"]);
        let t = &report.incidents[1].tally;
        let omega = (PI / 2.0) * (1.0 - 0.5) / 2.0;
        let expected = t.sum_w[6 * 2 + 1] / 100.0 / omega;
        assert!(t.sum_w[6 * 2 + 1] > 0.0);
        let brdf: f64 = row[7].parse().unwrap();
        assert!(
            (brdf - expected).abs() <= 1e-14 * expected,
            "{brdf} vs {expected}"
        );
        assert_eq!(brdf, t.brdf(6, 1), "printed value reads back exactly");
        assert_eq!(row[8].parse::<f64>().unwrap(), t.brdf_stderr(6, 1));
        assert_eq!(row[9].parse::<u64>().unwrap(), t.rays[6]);
        assert_eq!(
            row[10].parse::<f64>().unwrap(),
            t.brdf_stderr(6, 1),
            "one tile: stderr_ray is stderr"
        );
        let rays: u64 = text
            .lines()
            .skip(1 + 16)
            .step_by(2)
            .map(|l| l.split(',').nth(9).unwrap().parse::<u64>().unwrap())
            .sum();
        assert_eq!(rays, t.counters.escaped);
    }

    #[test]
    fn edges_are_rounded_to_a_nanodegree() {
        assert_eq!(edge(90.0, 1, 3), "30");
        assert_eq!(edge(90.0, 1, 7), "12.857142857");
        assert_eq!(edge(360.0, 7, 7), "360");
        assert_eq!(edge(90.0, 0, 7), "0");
        assert_eq!(edge(360.0, 1, 360), "1");
    }

    #[test]
    fn numbers_read_back_exactly_and_stay_short() {
        for x in [0.0, 0.1, 1.0 / 3.0, 2.5, 1e-5, 3.7e-12, 1e300, 123456.789] {
            let s = number(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
            assert!(s.len() <= 24, "{s}");
        }
        assert_eq!(number(30.0), "30");
        assert_eq!(number(1.5e-7), "1.5e-7");
    }

    #[test]
    fn awkward_channel_names_are_quoted() {
        assert_eq!(field("red"), "red");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }

    #[test]
    fn a_non_finite_bin_is_refused() {
        let mut report = crate::fixtures::io::report();
        report.incidents[0].tally.sum_w2[3] = f64::INFINITY;
        let err = write_table_csv(&report, &mut Vec::new()).unwrap_err();
        assert!(
            matches!(&err, Error::Encode { what, message } if what == WHAT && message.contains("stderr")),
            "{err}"
        );
    }

    #[test]
    fn a_channel_count_mismatch_is_refused() {
        let mut report = crate::fixtures::io::report();
        report.scene.material.channels.push("b".into());
        assert!(matches!(
            write_table_csv(&report, &mut Vec::new()),
            Err(Error::Encode { .. })
        ));
    }
}
