//! Canonical-unit scaling of decision variables (METHODS §4.6).
//!
//! Every NLP variable is `z = v / s` with `s` a characteristic magnitude of the variable `v`:
//! an explicit scale ([`crate::Phase::set_scale`], e.g. derived from canonical units of time,
//! mass, length and angle), or one derived automatically according to [`ScalingMode`].
//! Defect constraints are divided by the scale of their state; path and endpoint constraints by
//! the scales given with them; every goal by its own scale before its weight is applied.

/// How scales of variables without an explicit scale are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ScalingMode {
    /// Scale 1 (no scaling) unless set explicitly.
    None,
    /// `max(|lower|, |upper|)` when both bounds are finite, else 1.
    #[default]
    FromBounds,
    /// The largest absolute value of the initial guess of the variable (if > 0), else as
    /// `FromBounds`.
    FromGuess,
}
