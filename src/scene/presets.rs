//! Named conductors: RGB complex indices of refraction n + ik for `fresnel = "conductor"`.

/// A named conductor: its canonical name and (n, k) for the r, g and b channels, in that order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConductorPreset {
    /// Canonical name, as written back to scenes and run.json.
    pub name: &'static str,
    /// Real part n of the index of refraction, per r, g, b channel.
    pub eta: [f64; 3],
    /// Imaginary part (extinction coefficient) k, per r, g, b channel.
    pub k: [f64; 3],
}

/// Every preset, in the order they are listed to users.
pub const CONDUCTOR_PRESETS: [ConductorPreset; 4] = [
    ConductorPreset {
        name: "gold",
        eta: [0.143119, 0.374957, 1.44248],
        k: [3.98316, 2.38572, 1.60322],
    },
    ConductorPreset {
        name: "silver",
        eta: [0.155265, 0.116723, 0.138342],
        k: [4.82835, 3.12225, 2.14696],
    },
    ConductorPreset {
        name: "copper",
        eta: [0.200438, 0.924033, 1.10221],
        k: [3.91295, 2.45285, 2.14219],
    },
    ConductorPreset {
        name: "aluminium",
        eta: [1.65746, 0.880369, 0.521229],
        k: [9.22387, 6.26952, 4.837],
    },
];

/// What `material.preset` accepts, in words.
pub const PRESET_NAMES: &str =
    "one of \"gold\", \"silver\", \"copper\", \"aluminium\" (alias \"aluminum\")";

/// Looks a preset up by name; `aluminum` is an alias of `aluminium`.
pub fn conductor_preset(name: &str) -> Option<&'static ConductorPreset> {
    let canonical = if name == "aluminum" {
        "aluminium"
    } else {
        name
    };
    CONDUCTOR_PRESETS.iter().find(|p| p.name == canonical)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aluminum_is_an_alias_of_aluminium() {
        assert_eq!(conductor_preset("aluminum"), conductor_preset("aluminium"));
        assert_eq!(
            conductor_preset("aluminum").map(|p| p.name),
            Some("aluminium")
        );
    }

    #[test]
    fn unknown_preset_is_none() {
        assert!(conductor_preset("platinum").is_none());
        assert!(conductor_preset("Gold").is_none());
    }

    #[test]
    fn preset_values_are_physical() {
        for p in &CONDUCTOR_PRESETS {
            assert!(p.eta.iter().all(|&n| n > 0.0), "{}", p.name);
            assert!(p.k.iter().all(|&k| k >= 0.0), "{}", p.name);
        }
    }
}
