//! One spelling for every configuration choice of the circuit.
//!
//! Weights files, configuration files and command lines all name the same
//! switches (`shared`, `unconstrained`, `square`, `uniform`, …). This module
//! is their one home: each enum has [`Named::name`], [`Named::ALL`],
//! `Display`, `FromStr`, and — with the `serde` feature — a serde
//! representation that *is* that name, so the three can never drift apart.

use core::fmt;

/// An enum whose variants have fixed lower-case names.
pub trait Named: Sized + Copy + 'static {
    /// What the value configures, e.g. `"sharing"` (used in error messages).
    const WHAT: &'static str;
    /// Every variant, in declaration order.
    const ALL: &'static [Self];
    /// The variant's name, e.g. `"shared"`.
    fn name(self) -> &'static str;

    /// Every name, in declaration order (for help texts and errors).
    fn names() -> NameList<Self> {
        NameList(core::marker::PhantomData)
    }

    /// The variant called `name` (exact, lower case).
    fn from_name(name: &str) -> Result<Self, UnknownName> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.name() == name)
            .ok_or(UnknownName {
                what: Self::WHAT,
                expected: Self::names_str(),
            })
    }

    /// The names joined by `|`, e.g. `"shared|unshared"`.
    #[doc(hidden)]
    fn names_str() -> &'static str;
}

/// The names of a [`Named`] enum, displayed as `a, b or c`.
#[derive(Clone, Copy)]
pub struct NameList<T>(core::marker::PhantomData<T>);

impl<T: Named> fmt::Display for NameList<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = T::ALL.len();
        for (i, v) in T::ALL.iter().enumerate() {
            if i > 0 {
                f.write_str(if i + 1 == n { " or " } else { ", " })?;
            }
            f.write_str(v.name())?;
        }
        Ok(())
    }
}

/// A name that matches no variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct UnknownName {
    /// What was being named, e.g. `"sharing"`.
    pub what: &'static str,
    /// The accepted names joined by `|`.
    pub expected: &'static str,
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown {}: expected one of {}",
            self.what, self.expected
        )
    }
}

impl core::error::Error for UnknownName {}

/// Implement [`Named`], `Display` and `FromStr` for a fieldless enum from
/// its variant → name table: `named!(Type, "what it configures", { A =>
/// "a", B => "b" })`. The one naming mechanism of the workspace: the host
/// crates' enums (task, activation, algorithm, policy family) use it too,
/// with [`named_serde!`](crate::named_serde) for their serde form.
#[macro_export]
macro_rules! named {
    ($ty:ty, $what:literal, { $first:ident => $first_name:literal $(, $variant:ident => $name:literal)* $(,)? }) => {
        impl $crate::names::Named for $ty {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = &[<$ty>::$first $(, <$ty>::$variant)*];
            fn name(self) -> &'static str {
                match self {
                    <$ty>::$first => $first_name,
                    $(<$ty>::$variant => $name),*
                }
            }
            fn names_str() -> &'static str {
                concat!($first_name $(, "|", $name)*)
            }
        }

        impl core::fmt::Display for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str($crate::names::Named::name(*self))
            }
        }

        impl core::str::FromStr for $ty {
            type Err = $crate::names::UnknownName;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <$ty as $crate::names::Named>::from_name(s)
            }
        }
    };
}

/// serde for a [`Named`] enum: serialised as its name, deserialised from
/// exactly one of its names. Needs this crate's `serde` feature, and
/// `serde` as a dependency of the crate that expands it.
#[macro_export]
macro_rules! named_serde {
    ($ty:ty) => {
        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str($crate::names::Named::name(*self))
            }
        }

        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                d.deserialize_str($crate::names::NameVisitor::<$ty>::new())
            }
        }
    };
}

/// serde visitor that accepts exactly the names of `T`.
#[cfg(feature = "serde")]
#[doc(hidden)]
pub struct NameVisitor<T>(core::marker::PhantomData<T>);

#[cfg(feature = "serde")]
impl<T> NameVisitor<T> {
    /// A visitor.
    pub const fn new() -> Self {
        NameVisitor(core::marker::PhantomData)
    }
}

#[cfg(feature = "serde")]
impl<T> Default for NameVisitor<T> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(feature = "serde")]
impl<T: Named> serde::de::Visitor<'_> for NameVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "one of the {} names ({})", T::WHAT, T::names())
    }

    fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<T, E> {
        T::from_name(v).map_err(|_| E::invalid_value(serde::de::Unexpected::Str(v), &self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Init, Sharing, SignConstraint, Waveform};
    use core::str::FromStr;

    fn round_trip<T: Named + PartialEq + core::fmt::Debug + FromStr>() {
        for &v in T::ALL {
            assert_eq!(T::from_name(v.name()), Ok(v));
            assert!(v.name().chars().all(|c| c.is_ascii_lowercase()));
        }
        let err = T::from_name("nonsense").unwrap_err();
        assert_eq!(err.what, T::WHAT);
        // The joined list holds exactly the names, in order.
        let joined: std::vec::Vec<&str> = T::names_str().split('|').collect();
        let names: std::vec::Vec<&str> = T::ALL.iter().map(|v| v.name()).collect();
        assert_eq!(joined, names);
    }

    #[test]
    fn every_enum_round_trips_its_names() {
        round_trip::<Sharing>();
        round_trip::<SignConstraint>();
        round_trip::<Waveform>();
        round_trip::<Init>();
    }

    #[test]
    fn names_are_the_file_format_spellings() {
        assert_eq!(Sharing::Unshared.name(), "unshared");
        assert_eq!(SignConstraint::Constrained.name(), "constrained");
        assert_eq!(Waveform::Sine.name(), "sine");
        assert_eq!(Init::Uniform.name(), "uniform");
        assert_eq!(
            std::format!("{}", Sharing::names()),
            "shared or unshared".to_string()
        );
        assert_eq!(
            "sideways".parse::<Sharing>().unwrap_err().to_string(),
            "unknown sharing: expected one of shared|unshared"
        );
    }
}
