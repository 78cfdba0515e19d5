//! The one table of the settings: every key of the `[zonoreach]` table with its documentation
//! and its limits ([`Setting`], [`Limit`]), declared with the field and its default
//! ([`settings_section!`]). The validation checks the limits from the table
//! ([`PolicyError::OutOfRange`]), and the settings reference in the book is generated from it.

use super::PolicyError;
use core::fmt;

/// The longest length a setting may give, in state units (radii, the smallest BRT box extent,
/// the hysteresis band): far beyond any experiment, and small enough that squares and sums of
/// such lengths stay finite.
pub const MAX_LENGTH: f64 = 1e6;

/// The largest `brt.box_margin` (the BRT box is the FRT's extent grown by this fraction):
/// beyond it the grid's spacing is so coarse that no node is near the tube.
pub const MAX_BOX_MARGIN: f64 = 100.0;

/// The largest `brt.horizon_factor`: the local BRT's horizon is at most ten FRT horizons (it
/// needs to cover the tube, k steps). With [`MIN_CFL`] it keeps the grid solver's CFL step count
/// far from its limit (`hj::MAX_STEPS`) at the paper's scales; the count also depends on the
/// box each replan computes, so a combination of large settings can still reach the limit, a
/// typed error before any solve work.
pub const MAX_BRT_HORIZON_FACTOR: f64 = 10.0;

/// The largest `plan.frt_stretch`: the FRT's step is at most 64 plant periods.
pub const MAX_FRT_STRETCH: usize = 64;

/// The smallest CFL number: below it a solve takes more than 15 times the steps of the default
/// 0.75 for no accuracy the scheme can use.
pub const MIN_CFL: f64 = 0.05;

/// The values a setting may take, checked by the validation and printed in its messages and in
/// the settings reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// Any value of the setting's type (a choice, a flag, a list: their rules are in the
    /// setting's documentation and checked with the settings they depend on).
    Any,
    /// An integer in `min..=max`.
    Count {
        /// The least value.
        min: usize,
        /// The greatest value.
        max: usize,
    },
    /// A finite real number in the interval from `min` to `max`, each end included unless it
    /// is open.
    Real {
        /// The lower end.
        min: f64,
        /// Whether `min` itself is excluded.
        min_open: bool,
        /// The upper end.
        max: f64,
        /// Whether `max` itself is excluded.
        max_open: bool,
    },
}

impl Limit {
    /// The closed interval [min, max].
    #[must_use]
    pub const fn closed(min: f64, max: f64) -> Self {
        Self::Real {
            min,
            min_open: false,
            max,
            max_open: false,
        }
    }

    /// The interval (min, max], open below.
    #[must_use]
    pub const fn above(min: f64, max: f64) -> Self {
        Self::Real {
            min,
            min_open: true,
            max,
            max_open: false,
        }
    }

    /// The integers `min..=max`.
    #[must_use]
    pub const fn count(min: usize, max: usize) -> Self {
        Self::Count { min, max }
    }

    /// Whether `value` is within the limit (NaN never is).
    #[must_use]
    pub fn admits(&self, value: f64) -> bool {
        match *self {
            Self::Any => true,
            Self::Count { min, max } => value >= min as f64 && value <= max as f64,
            Self::Real {
                min,
                min_open,
                max,
                max_open,
            } => {
                let lo = if min_open { value > min } else { value >= min };
                let hi = if max_open { value < max } else { value <= max };
                value.is_finite() && lo && hi
            }
        }
    }

    /// `value`, checked against this limit, as messages print it: a count as the integer it
    /// is, any other value in Rust's shortest round-trip form (`{:?}`: `1e-300`, `-2.0`).
    #[must_use]
    pub fn given(&self, value: f64) -> impl fmt::Display {
        Given {
            count: matches!(self, Self::Count { .. }),
            value,
        }
    }
}

/// A value as [`Limit::given`] prints it.
struct Given {
    /// Whether the limit is a count.
    count: bool,
    /// The value.
    value: f64,
}

impl fmt::Display for Given {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A count's value is a usize as f64: exact, and printed as that integer, up to 2^53.
        let v = self.value;
        if self.count && (0.0..=9_007_199_254_740_992.0).contains(&v) && v == v as u64 as f64 {
            write!(f, "{v:.0}")
        } else {
            write!(f, "{v:?}")
        }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Any => write!(f, "any value of its type"),
            Self::Count { min, max } if max == usize::MAX => {
                write!(f, "an integer, at least {min}")
            }
            Self::Count { min, max } => write!(f, "an integer in {min}..={max}"),
            Self::Real {
                min,
                min_open,
                max,
                max_open,
            } => write!(
                f,
                "a number in {}{}, {}{}",
                if min_open { "(" } else { "[" },
                Number(min),
                Number(max),
                if max_open { ")" } else { "]" }
            ),
        }
    }
}

/// A limit's end as the settings reference writes it: `1e6` rather than `1000000`.
struct Number(f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.abs() >= 1e4 {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// One key of the `[zonoreach]` table: its dotted name below `zonoreach`, what it does and its
/// limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The key below `zonoreach`, e.g. `"plan.frt_stretch"`.
    pub key: &'static str,
    /// What it does (the field's documentation, one line per source line).
    pub doc: &'static str,
    /// Its limit, checked by the validation.
    pub limit: Limit,
    /// A further condition that depends on other settings or on the build (`""` for none),
    /// checked by the validation too.
    pub also: &'static str,
}

/// A section of the `[zonoreach]` table: its key, what it is about and its settings.
#[derive(Debug, Clone, Copy)]
pub struct Section {
    /// The section's key below `zonoreach` (`""` for the table itself).
    pub key: &'static str,
    /// What the section is about.
    pub doc: &'static str,
    /// Its settings, in declaration order.
    pub settings: &'static [Setting],
}

/// [`PolicyError::OutOfRange`] unless `value` is within `limit`.
pub(super) fn check(name: &'static str, limit: Limit, value: f64) -> Result<(), PolicyError> {
    if limit.admits(value) {
        Ok(())
    } else {
        Err(PolicyError::OutOfRange { name, limit, value })
    }
}

/// A section of the settings declared once: each field with its documentation, its type, its
/// default, (after a comma) its numeric [`Limit`] and (after `=>`) a further condition the
/// validation checks with the settings it depends on. It makes the struct, its `Default` (the declared defaults),
/// `SECTION` (the table's rows, [`Section`]) and `check_limits` (every limit, in order).
macro_rules! settings_section {
    (
        $(#[doc = $sdoc:literal])*
        pub struct $name:ident = $key:literal {
            $(
                $(#[doc = $doc:literal])*
                pub $field:ident : $ty:ty = $default:expr $(, $limit:expr)? $(=> $also:literal)? ;
            )*
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(
            feature = "serde",
            derive(serde::Serialize, serde::Deserialize),
            serde(default, deny_unknown_fields)
        )]
        pub struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )* }
            }
        }

        impl $name {
            /// This section's rows of the settings' table (keys, documentation, limits).
            pub const SECTION: $crate::policy::Section = $crate::policy::Section {
                key: $key,
                doc: concat!($($sdoc, "\n",)*),
                settings: &[ $(
                    $crate::policy::Setting {
                        key: concat!($key, ".", stringify!($field)),
                        doc: concat!($($doc, "\n",)*),
                        limit: settings_section!(@limit $($limit)?),
                        also: settings_section!(@also $($also)?),
                    },
                )* ],
            };

            /// Every limit of [`Self::SECTION`], in order.
            #[allow(clippy::cast_precision_loss, trivial_numeric_casts)]
            pub(super) fn check_limits(&self) -> Result<(), PolicyError> {
                $( $(
                    $crate::policy::limits::check(
                        concat!($key, ".", stringify!($field)),
                        $limit,
                        self.$field as f64,
                    )?;
                )? )*
                Ok(())
            }
        }
    };
    (@limit) => { $crate::policy::Limit::Any };
    (@limit $limit:expr) => { $limit };
    (@also) => { "" };
    (@also $also:literal) => { $also };
}
pub(super) use settings_section;
