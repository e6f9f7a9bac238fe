//! Incident directions: the product `theta_i_deg` × `phi_i_deg` (θ-major) or an explicit
//! `incident` list; every angle in range, no direction repeated, and the total ray count bounded.

use super::field::{
    MAX_INCIDENT, MAX_RAYS, MAX_THETA_I_DEG, MAX_TOTAL_RAYS, fmt_num, integer, number,
};
use super::raw::{NumOrList, RawBeam, RawIncident};
use super::{Beam, Incident, Sampling};
use crate::{Error, Result};

/// Most replicates of a stratified or Sobol beam.
pub const MAX_REPLICATES: u64 = 64;

/// Validates `[beam]` of a scene with `realizations` tiles.
pub(super) fn beam(raw: RawBeam, realizations: usize) -> Result<Beam> {
    let rays = integer("beam.rays", raw.rays, 1_000_000, 1, MAX_RAYS)?;
    let incident = match (&raw.incident, &raw.theta_i_deg, &raw.phi_i_deg) {
        (Some(list), None, None) => explicit_incident(list)?,
        (Some(_), _, _) => {
            return Err(Error::field(
                "beam.incident",
                "(a list)",
                "either beam.incident or beam.theta_i_deg / beam.phi_i_deg, not both",
            ));
        }
        (None, theta, phi) => {
            let theta = match theta {
                None => vec![0.0, 30.0, 60.0],
                Some(v) => angles("beam.theta_i_deg", v, Range::Theta)?,
            };
            let phi = match phi {
                None => vec![0.0],
                Some(v) => angles("beam.phi_i_deg", v, Range::Phi)?,
            };
            if theta
                .len()
                .checked_mul(phi.len())
                .is_none_or(|n| n > MAX_INCIDENT)
            {
                return Err(Error::field(
                    "beam.theta_i_deg",
                    format!(
                        "({} angles, with {} in beam.phi_i_deg)",
                        theta.len(),
                        phi.len()
                    ),
                    format!("at most {MAX_INCIDENT} incident directions (theta × phi) in all"),
                ));
            }
            theta
                .iter()
                .flat_map(|&t| {
                    phi.iter().map(move |&p| Incident {
                        theta_i_deg: t,
                        phi_i_deg: p,
                    })
                })
                .collect()
        }
    };
    let rays = check_rays("beam.rays", rays, incident.len())?;
    let (sampling, replicates) = sampling(&raw, rays, realizations)?;
    Ok(Beam {
        rays,
        incident,
        sampling,
        replicates,
    })
}

/// `beam.replicates` when the scene does not give it, for `per_tile` rays per direction and
/// tile: 1 for independent rays, else 16 for one tile (whose errors come from the replicates
/// alone, on 15 degrees of freedom like those of the default 16-tile ensemble) and 2 for an
/// ensemble (whose errors come from the spread between tiles; the
/// replicates give each tile's ray error), but never more than `per_tile` (each replicate
/// needs a ray).
pub fn default_replicates(sampling: Sampling, realizations: usize, per_tile: u64) -> u32 {
    let k = match sampling {
        Sampling::Independent => return 1,
        _ if realizations > 1 => 2,
        _ => 16,
    };
    k.min(per_tile.min(u64::from(u32::MAX)) as u32).max(1)
}

/// `beam.sampling` and `beam.replicates`: independent rays have one replicate; stratified and
/// Sobol beams 2 to [`MAX_REPLICATES`] ([`default_replicates`] when absent), and every
/// replicate of every realization needs a ray.
fn sampling(raw: &RawBeam, rays: u64, realizations: usize) -> Result<(Sampling, u32)> {
    let per_tile = rays / realizations.max(1) as u64;
    let sampling = match raw.sampling.as_deref() {
        // Sobol starts by default; a tile of one ray can only have independent ones.
        None if per_tile < 2 => Sampling::Independent,
        None => Sampling::Sobol,
        Some(s) => Sampling::from_name(s).ok_or_else(|| {
            Error::field(
                "beam.sampling",
                format!("{s:?}"),
                "\"independent\", \"stratified\" or \"sobol\"",
            )
        })?,
    };
    if sampling == Sampling::Independent {
        return match raw.replicates {
            None | Some(1) => Ok((sampling, 1)),
            Some(v) => Err(Error::field(
                "beam.replicates",
                v,
                "1 or absent with beam.sampling = \"independent\" (independent rays give their \
                 own standard errors; replicates are for \"stratified\" and \"sobol\")",
            )),
        };
    }
    let default = u64::from(default_replicates(sampling, realizations, per_tile)).max(2);
    let k = integer(
        "beam.replicates",
        raw.replicates,
        default,
        2,
        MAX_REPLICATES,
    )?;
    if per_tile < k {
        return Err(Error::field(
            "beam.replicates",
            k,
            format!(
                "at most the rays of each realization ({per_tile} = beam.rays / \
                 surface.realizations): every replicate needs a ray"
            ),
        ));
    }
    Ok((sampling, k as u32))
}

/// `rays` per incident direction for `directions` directions, within the beam's limits: 1 to
/// [`MAX_RAYS`] per direction and at most [`MAX_TOTAL_RAYS`] in all. `field` names the value in
/// the error (`beam.rays`, or a flag such as `--rays` that overrides it), so every ray count a
/// command accepts obeys the scene's rule.
pub fn check_rays(field: &str, rays: u64, directions: usize) -> Result<u64> {
    if !(1..=MAX_RAYS).contains(&rays) {
        return Err(Error::field(
            field,
            rays,
            format!("an integer from 1 to {MAX_RAYS}"),
        ));
    }
    let total = u128::from(rays) * directions as u128;
    if total > u128::from(MAX_TOTAL_RAYS) {
        return Err(Error::field(
            field,
            rays,
            format!(
                "{field} × incident directions at most 10^12 (here {directions} directions, \
                 {total} rays in all)"
            ),
        ));
    }
    Ok(rays)
}

/// The accepted range of an incident angle.
#[derive(Clone, Copy)]
enum Range {
    /// θi in [0, [`MAX_THETA_I_DEG`]].
    Theta,
    /// φi in [0, 360).
    Phi,
}

impl Range {
    fn contains(self, v: f64) -> bool {
        match self {
            Range::Theta => (0.0..=MAX_THETA_I_DEG).contains(&v),
            Range::Phi => (0.0..360.0).contains(&v),
        }
    }

    fn text(self) -> String {
        match self {
            Range::Theta => format!(
                "a finite angle in [0, {MAX_THETA_I_DEG}] degrees (closer to grazing, a beam \
                 along a lattice axis travels too many tiles before its first hit)"
            ),
            Range::Phi => "a finite angle in [0, 360) degrees".to_owned(),
        }
    }
}

/// A non-empty list of distinct finite angles in `range`.
fn angles(field: &str, value: &NumOrList, range: Range) -> Result<Vec<f64>> {
    let expected = format!("a number or a non-empty list, each {}", range.text());
    let values = match value {
        NumOrList::One(v) => vec![*v],
        NumOrList::Many(v) if v.is_empty() => return Err(Error::field(field, "[]", expected)),
        NumOrList::Many(v) => v.clone(),
    };
    if values.len() > MAX_INCIDENT {
        return Err(Error::field(
            field,
            format!("({} angles)", values.len()),
            format!("at most {MAX_INCIDENT} angles"),
        ));
    }
    let many = matches!(value, NumOrList::Many(_));
    let name = |i: usize| {
        if many {
            format!("{field}[{i}]")
        } else {
            field.to_owned()
        }
    };
    let out = values
        .into_iter()
        .enumerate()
        .map(|(i, v)| number(&name(i), v, range.contains(v), &expected))
        .collect::<Result<Vec<f64>>>()?;
    if let Some((_, later)) = first_repeat(out.len(), |i| (out[i], 0.0)) {
        return Err(Error::field(
            name(later),
            fmt_num(out[later]),
            "distinct angles: this one is already listed (incident directions must not repeat)",
        ));
    }
    Ok(out)
}

/// The first (earlier, later) pair of indices with equal keys, in sorted order, if any.
fn first_repeat(n: usize, key: impl Fn(usize) -> (f64, f64)) -> Option<(usize, usize)> {
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(a.cmp(&b))
    });
    order
        .windows(2)
        .find(|w| key(w[0]) == key(w[1]))
        .map(|w| (w[0], w[1]))
}

fn explicit_incident(list: &[RawIncident]) -> Result<Vec<Incident>> {
    if list.is_empty() || list.len() > MAX_INCIDENT {
        return Err(Error::field(
            "beam.incident",
            format!("({} directions)", list.len()),
            format!("1 to {MAX_INCIDENT} incident directions"),
        ));
    }
    let mut out = Vec::with_capacity(list.len());
    for (i, d) in list.iter().enumerate() {
        let theta_i_deg = number(
            &format!("beam.incident[{i}].theta_i_deg"),
            d.theta_i_deg,
            Range::Theta.contains(d.theta_i_deg),
            &Range::Theta.text(),
        )?;
        let phi_i_deg = number(
            &format!("beam.incident[{i}].phi_i_deg"),
            d.phi_i_deg,
            Range::Phi.contains(d.phi_i_deg),
            &Range::Phi.text(),
        )?;
        out.push(Incident {
            theta_i_deg,
            phi_i_deg,
        });
    }
    let key = |i: usize| (out[i].theta_i_deg, out[i].phi_i_deg);
    if let Some((earlier, later)) = first_repeat(out.len(), key) {
        let d = out[later];
        return Err(Error::field(
            format!("beam.incident[{later}]"),
            format!(
                "{{ theta_i_deg = {}, phi_i_deg = {} }}",
                fmt_num(d.theta_i_deg),
                fmt_num(d.phi_i_deg)
            ),
            format!(
                "an incident direction not already listed (it repeats beam.incident[{earlier}])"
            ),
        ));
    }
    Ok(out)
}
