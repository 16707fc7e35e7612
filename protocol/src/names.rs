//! Validated names that become segments of key expressions or name things on the wire: the
//! site, a defender's id, a coordinator's name and an intruder's id.
//!
//! A name is spliced into a Zenoh key such as `perimeter/{site}/pose/{id}`. Characters like
//! `*`, `$`, `/`, `#` or `?` would change what the key means (a wildcard, a new chunk, a
//! selector), so every name is checked once, when it is made, and the types carry the proof:
//! a function that takes a [`Site`] or a [`DefenderId`] can build its key without failing.
//! The rule is the same for all of them: 1 to [`MAX_NAME_LEN`] characters of `[A-Za-z0-9_-]`.

use std::fmt;

use serde::{Deserialize, Serialize};

/// The longest name accepted, in characters (all of them ASCII).
pub const MAX_NAME_LEN: usize = 64;

/// Why a string cannot be used as a name in a key expression.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    #[error("{what} must not be empty")]
    Empty { what: &'static str },
    #[error("{what} is {len} bytes long; at most {MAX_NAME_LEN} characters are allowed")]
    TooLong { what: &'static str, len: usize },
    #[error("{what} {value:?} contains {found:?}; only letters, digits, '_' and '-' are allowed")]
    BadCharacter { what: &'static str, value: String, found: char },
}

fn check(what: &'static str, value: &str) -> Result<(), KeyError> {
    if value.is_empty() {
        return Err(KeyError::Empty { what });
    }
    // Length first, so that the value quoted by `BadCharacter` is short.
    if value.len() > MAX_NAME_LEN {
        return Err(KeyError::TooLong { what, len: value.len() });
    }
    if let Some(found) = value.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-')) {
        return Err(KeyError::BadCharacter { what, value: value.to_owned(), found });
    }
    Ok(())
}

/// Defines a validated name type: `new`, `as_str`, `Display`, `FromStr`, and serde as a plain
/// string that is validated again when deserialized.
macro_rules! name_type {
    ($(#[$doc:meta])* $name:ident, $what:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        #[serde(try_from = "String", into = "String")]
        pub struct $name(String);

        impl $name {
            /// Checks `value` (1 to [`MAX_NAME_LEN`] characters of `[A-Za-z0-9_-]`).
            pub fn new(value: impl Into<String>) -> Result<Self, KeyError> {
                let value = value.into();
                check($what, &value)?;
                Ok(Self(value))
            }

            /// The name as it appears in keys.
            pub fn as_str(&self) -> &str {
                &self.0
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&self.0)
            }
        }

        impl std::str::FromStr for $name {
            type Err = KeyError;
            fn from_str(value: &str) -> Result<Self, KeyError> {
                Self::new(value)
            }
        }

        impl TryFrom<String> for $name {
            type Error = KeyError;
            fn try_from(value: String) -> Result<Self, KeyError> {
                Self::new(value)
            }
        }

        impl From<$name> for String {
            fn from(name: $name) -> String {
                name.0
            }
        }

        impl AsRef<str> for $name {
            fn as_ref(&self) -> &str {
                &self.0
            }
        }
    };
}

name_type!(
    /// The deployment a process belongs to: the `{site}` in `perimeter/{site}/...`
    /// (the `--site` flag, `default` unless told otherwise).
    Site,
    "site"
);

name_type!(
    /// A defender's id, as in the scenario's `[[defender]] id` and the agent's `--id`.
    DefenderId,
    "defender id"
);

name_type!(
    /// A coordinator instance's name, for its liveliness token (several may run; one leads).
    CoordinatorName,
    "coordinator name"
);

name_type!(
    /// An intruder's id, as in the scenario's `[[intruder.extra]] id` (the first intruder's is
    /// [`FIRST_INTRUDER`]): which track an `IntruderSample` is of.
    IntruderId,
    "intruder id"
);

/// The id of the first intruder, the scenario's `[intruder.motion]`, and of every sample that
/// names none (a tracker's JSON without `id`).
pub const FIRST_INTRUDER: &str = "i1";

impl IntruderId {
    /// [`FIRST_INTRUDER`].
    pub fn first() -> Self {
        Self(FIRST_INTRUDER.to_owned())
    }

    /// Whether this is [`FIRST_INTRUDER`].
    pub fn is_first(&self) -> bool {
        self.0 == FIRST_INTRUDER
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_letters_digits_underscore_and_dash() {
        for ok in ["d1", "D_10", "north-gate", "a", &"x".repeat(MAX_NAME_LEN)] {
            assert_eq!(DefenderId::new(ok).map(|id| id.to_string()), Ok(ok.to_owned()));
        }
    }

    #[test]
    fn refuses_characters_that_change_a_key() {
        for bad in ["a*", "a/b", "$x", "#", "what?", "a b", "é", "**", "d1\n"] {
            let err = Site::new(bad).expect_err(bad);
            assert!(matches!(err, KeyError::BadCharacter { .. }), "{bad}: {err}");
        }
    }

    #[test]
    fn refuses_empty_and_overlong_names() {
        assert_eq!(CoordinatorName::new(""), Err(KeyError::Empty { what: "coordinator name" }));
        let long = "x".repeat(MAX_NAME_LEN + 1);
        assert!(matches!(DefenderId::new(long), Err(KeyError::TooLong { .. })));
    }

    #[test]
    fn error_names_the_kind_of_name_and_the_character() {
        let err = DefenderId::new("d/1").expect_err("slash is refused");
        assert_eq!(
            err.to_string(),
            "defender id \"d/1\" contains '/'; only letters, digits, '_' and '-' are allowed"
        );
    }

    #[test]
    fn serde_is_a_plain_string_and_validates_on_the_way_in() {
        let id = DefenderId::new("d7").expect("valid id");
        assert_eq!(serde_json::to_string(&id).expect("serializes"), "\"d7\"");
        assert_eq!(serde_json::from_str::<DefenderId>("\"d7\"").expect("valid"), id);
        let err = serde_json::from_str::<DefenderId>("\"d*\"").expect_err("wildcard refused");
        assert!(err.to_string().contains("contains '*'"), "{err}");
    }
}
