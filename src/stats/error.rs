//! Why a statistical test could not be computed.

/// A statistical test was given input it cannot judge. The test is not failed: it did not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// No cells (or no tests) were given.
    #[error("{what}: no cells")]
    Empty { what: &'static str },
    /// Two slices that must pair up cell by cell have different lengths.
    #[error("{what}: {left} has {left_len} entries but {right} has {right_len}")]
    LengthMismatch {
        what: &'static str,
        left: &'static str,
        left_len: usize,
        right: &'static str,
        right_len: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what}: {slice}[{index}] = {value} is not finite")]
    NonFinite {
        what: &'static str,
        slice: &'static str,
        index: usize,
        value: f64,
    },
    /// An input value that must be >= 0 (a count, an expected count, a standard error) is
    /// negative.
    #[error("{what}: {slice}[{index}] = {value} is negative")]
    Negative {
        what: &'static str,
        slice: &'static str,
        index: usize,
        value: f64,
    },
    /// Every expected count is zero: there is no hypothesis to test.
    #[error("{what}: every expected count is zero")]
    ZeroExpected { what: &'static str },
    /// After pooling and leaving out cells there are no degrees of freedom left.
    #[error(
        "{what}: {cells} usable cells and {fitted_params} fitted parameters leave no degrees of freedom"
    )]
    NoDegreesOfFreedom {
        what: &'static str,
        cells: usize,
        fitted_params: usize,
    },
    /// A parameter of the test itself (threshold, significance level) is out of range.
    #[error("{what}: {name} = {value}: {expected}")]
    InvalidParameter {
        what: &'static str,
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
}

/// Checks that `a` and `b` pair up.
pub(crate) fn same_len(
    what: &'static str,
    (left, a): (&'static str, usize),
    (right, b): (&'static str, usize),
) -> Result<(), StatsError> {
    if a != b {
        return Err(StatsError::LengthMismatch {
            what,
            left,
            left_len: a,
            right,
            right_len: b,
        });
    }
    Ok(())
}

/// Checks that every value is finite, and also >= 0 when `non_negative`.
pub(crate) fn check_values(
    what: &'static str,
    slice: &'static str,
    values: &[f64],
    non_negative: bool,
) -> Result<(), StatsError> {
    for (index, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            return Err(StatsError::NonFinite {
                what,
                slice,
                index,
                value,
            });
        }
        if non_negative && value < 0.0 {
            return Err(StatsError::Negative {
                what,
                slice,
                index,
                value,
            });
        }
    }
    Ok(())
}
