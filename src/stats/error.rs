//! Why a statistical test could not be computed.

/// A statistical test was given input it cannot judge. The test is not failed: it did not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// No cells (or no tests) were given.
    #[error("{what}: no cells")]
    Empty {
        /// The test that refused, such as `"Pearson chi-square"` or `"Sidak correction"`.
        what: &'static str,
    },
    /// Two slices that must pair up cell by cell have different lengths.
    #[error("{what}: {left} has {left_len} entries but {right} has {right_len}")]
    LengthMismatch {
        /// The test that refused, such as `"Pearson chi-square"`.
        what: &'static str,
        /// Name of the first slice, such as `"observed"` or `"values"`.
        left: &'static str,
        /// Number of entries in the first slice.
        left_len: usize,
        /// Name of the second slice, such as `"expected"` or `"stderrs"`.
        right: &'static str,
        /// Number of entries in the second slice.
        right_len: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what}: {slice}[{index}] = {value} is not finite")]
    NonFinite {
        /// The test that refused, such as `"chi-square against standard errors"`.
        what: &'static str,
        /// Name of the input slice holding the value, such as `"values"` or `"stderrs"`.
        slice: &'static str,
        /// Position of the value in that slice (the cell index).
        index: usize,
        /// The offending value: NaN, +∞ or −∞.
        value: f64,
    },
    /// An input value that must be >= 0 (a count, an expected count, a standard error) is
    /// negative.
    #[error("{what}: {slice}[{index}] = {value} is negative")]
    Negative {
        /// The test that refused, such as `"Pearson chi-square"`.
        what: &'static str,
        /// Name of the input slice holding the value, such as `"observed"` or `"stderrs"`.
        slice: &'static str,
        /// Position of the value in that slice (the cell index).
        index: usize,
        /// The offending (negative) value.
        value: f64,
    },
    /// Every expected count is zero: there is no hypothesis to test.
    #[error("{what}: every expected count is zero")]
    ZeroExpected {
        /// The test that refused, such as `"Pearson chi-square"`.
        what: &'static str,
    },
    /// After pooling and leaving out cells there are no degrees of freedom left.
    #[error(
        "{what}: {cells} usable cells and {fitted_params} fitted parameters leave no degrees of freedom"
    )]
    NoDegreesOfFreedom {
        /// The test that refused, such as `"chi-square against standard errors"`.
        what: &'static str,
        /// Cells left after pooling and after leaving out cells with too few paths or a zero
        /// standard error.
        cells: usize,
        /// Parameters of the prediction fitted to the same data, each costing one degree of
        /// freedom.
        fitted_params: usize,
    },
    /// A parameter of the test itself (threshold, significance level) is out of range.
    #[error("{what}: {name} = {value}: {expected}")]
    InvalidParameter {
        /// The test that refused, such as `"Sidak correction"`.
        what: &'static str,
        /// Name of the parameter, such as `"alpha"` or `"min_expected"`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The range the parameter must lie in, such as `"a significance level in (0, 1)"`.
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
