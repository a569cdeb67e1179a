//! Enums written as their names: `Display` prints the name and `FromStr` reads it back.

/// Implements `Display` as `self.$name()` and `FromStr` as the one of `$all` with that name;
/// any other text is the error `$unknown(text)`.
macro_rules! display_and_parse_by_name {
    ($t:ty, $name:ident, $all:expr, $unknown:expr) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.$name())
            }
        }

        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
                let unknown: fn(&str) -> String = $unknown;
                $all.into_iter()
                    .find(|v| v.$name() == s)
                    .ok_or_else(|| unknown(s))
            }
        }
    };
}
