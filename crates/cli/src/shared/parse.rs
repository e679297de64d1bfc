//! Flag values: times of day, points, strategy lists.

use anyhow::{Result, bail};
use person_search_core::grid::Point;
use person_search_core::planner::Strategy;

/// Parses seconds (`3600`, `-5.5`) or a time of day `HH:MM[:SS]`.
pub fn parse_time_of_day(text: &str) -> Result<f64> {
    let t = text.trim();
    if let Ok(v) = t.parse::<f64>()
        && v.is_finite()
    {
        return Ok(v);
    }
    let parts: Vec<&str> = t.split(':').collect();
    let parsed: Option<Vec<u32>> = parts.iter().map(|p| p.parse::<u32>().ok()).collect();
    match (parts.len(), parsed.as_deref()) {
        (2, Some(&[h, m])) if h < 24 && m < 60 => Ok(f64::from(h * 3600 + m * 60)),
        (3, Some(&[h, m, s])) if h < 24 && m < 60 && s < 60 => Ok(f64::from(h * 3600 + m * 60 + s)),
        _ => bail!("{text:?} is not a time (expected seconds or HH:MM[:SS], e.g. 13:30)"),
    }
}

/// Parses `X,Y`.
pub fn parse_point(flag: &str, text: &str) -> Result<Point> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y] = parts.as_slice() else {
        bail!("{flag} {text:?}: expected two numbers X,Y in metres (e.g. 12.5,-3)");
    };
    let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>()) else {
        bail!("{flag} {text:?}: expected two numbers X,Y in metres (e.g. 12.5,-3)");
    };
    if !(x.is_finite() && y.is_finite()) {
        bail!("{flag} {text:?}: coordinates must be finite");
    }
    Ok(Point::new(x, y))
}

/// A strategy on the command line (`--strategy`), by its id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// Person Search Behavior Tree: the best candidate by the paper's dtmc analysis.
    Psbt,
    /// PSBT's candidates ranked by the exact schedule engine.
    PsbtExact,
    /// Greedy: the admissible cell of largest rate.
    Gm,
    /// Greedy: the nearest of the n_lambda cells of largest rate.
    Gc,
    /// n random admissible cells.
    Rnd,
    /// Wait at the help location.
    W,
    /// PSBT's places searched through without waiting.
    Nw,
    /// Beyond the paper: places, order, waits and wait durations for the objective.
    PsbtOpt,
}

impl From<StrategyArg> for Strategy {
    fn from(s: StrategyArg) -> Self {
        match s {
            StrategyArg::Psbt => Strategy::Psbt,
            StrategyArg::PsbtExact => Strategy::PsbtExact,
            StrategyArg::Gm => Strategy::Gm,
            StrategyArg::Gc => Strategy::Gc,
            StrategyArg::Rnd => Strategy::Rnd,
            StrategyArg::W => Strategy::W,
            StrategyArg::Nw => Strategy::Nw,
            StrategyArg::PsbtOpt => Strategy::PsbtOpt,
        }
    }
}

/// The strategies of `--strategies` (default: all), each once, in the order given.
pub fn parse_strategies(ids: Option<&[StrategyArg]>) -> Result<Vec<Strategy>> {
    let Some(ids) = ids else {
        return Ok(Strategy::ALL.to_vec());
    };
    let mut out = Vec::new();
    for &id in ids {
        let s = Strategy::from(id);
        if !out.contains(&s) {
            out.push(s);
        }
    }
    if out.is_empty() {
        bail!("--strategies: no strategy given");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_values_are_the_ids() {
        use clap::ValueEnum;
        for v in StrategyArg::value_variants() {
            let name = v.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(Strategy::from(*v).id(), name);
        }
        assert_eq!(StrategyArg::value_variants().len(), Strategy::ALL.len());
    }

    #[test]
    fn times_of_day() {
        assert_eq!(parse_time_of_day("0").unwrap(), 0.0);
        assert_eq!(parse_time_of_day("13:30").unwrap(), 48_600.0);
        assert_eq!(parse_time_of_day("07:05:09").unwrap(), 25_509.0);
        assert_eq!(parse_time_of_day("-5.5").unwrap(), -5.5);
        assert!(parse_time_of_day("25:00").is_err());
        assert!(parse_time_of_day("nan").is_err());
        assert!(parse_time_of_day("12:xx").is_err());
    }
}
