//! Reading and checking a robot profile.

use awda_schema::RobotProfile;
use std::path::Path;

/// Parses a profile and checks that its numbers make sense.
pub fn parse_profile(text: &str) -> Result<RobotProfile, String> {
    let p: RobotProfile = toml::from_str(text).map_err(|e| e.to_string())?;
    let positive = [
        ("action.metres_per_unit", p.action.metres_per_unit),
        ("action.max_component", p.action.max_component),
        ("move.gain", p.motion.gain),
        ("move.tolerance", p.motion.tolerance),
        ("grasp.centre_tolerance", p.grasp.centre_tolerance),
        ("depth.max_range", p.depth.max_range),
        ("control_rate_hz", p.control_rate_hz),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("{name} must be positive and finite, is {v}"));
        }
    }
    for i in 0..3 {
        let (lo, hi) = (p.workspace.low[i], p.workspace.high[i]);
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "workspace axis {i}: low {lo} must be below high {hi}"
            ));
        }
    }
    if !p.eye_in_hand.intrinsics.is_valid() {
        return Err("eye_in_hand.intrinsics invalid".into());
    }
    if p.safety.watchdog_ms == 0 {
        return Err("safety.watchdog_ms must be positive".into());
    }
    if p.link.stale_ms == 0 {
        return Err("link.stale_ms must be positive".into());
    }
    Ok(p)
}

/// Reads and checks a profile file; returns it with its text (recordings keep the text).
pub fn load_profile(path: &Path) -> Result<(RobotProfile, String), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let p = parse_profile(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((p, text))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> String {
        let path = format!("{}/../../profiles/{name}", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(path).unwrap()
    }

    #[test]
    fn a_profile_without_a_link_section_gets_the_defaults() {
        let text = shipped("metaworld-sawyer.toml");
        let cut = &text[..text.find("[link]").unwrap()];
        let old = parse_profile(cut).unwrap();
        assert_eq!(old.link, awda_schema::profile::LinkLimits::default());
        assert_eq!(
            parse_profile(&text).unwrap(),
            old,
            "the shipped values are the defaults"
        );
        let panda = parse_profile(&shipped("robosuite-panda.toml")).unwrap();
        assert_eq!(panda.link, awda_schema::profile::LinkLimits::default());
        let partial = format!("{cut}\n[link]\nstale_ms = 250\n");
        let p = parse_profile(&partial).unwrap();
        assert_eq!((p.link.stale_ms, p.link.keepalive_probes), (250, 3));
        assert!(parse_profile(&format!("{cut}\n[link]\nstale_ms = 0\n")).is_err());
    }
}
