//! One definition per wire enum: the `#[repr(u8)]` enum, its decode from a
//! byte (`TryFrom<u8>`, refusing every byte that is not one of its codes) and
//! each code's name for people, all from a single list, so that a code added
//! to the enum cannot be forgotten in the decode or the name.

/// A wire byte that is not a known code of the enum `what`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{what} code {value} is unknown")]
pub struct UnknownCode {
    /// The enum the byte was decoded as.
    pub what: &'static str,
    /// The offending byte.
    pub value: u8,
}

/// `wire_enum! { /// doc  pub enum Name ("what") { /// doc  Variant = 1 => "name", ... } }`
#[macro_export]
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal => $label:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $code ),+
        }

        impl TryFrom<u8> for $name {
            type Error = $crate::wire_enum::UnknownCode;
            fn try_from(value: u8) -> Result<$name, $crate::wire_enum::UnknownCode> {
                match value {
                    $( $code => Ok($name::$variant), )+
                    value => Err($crate::wire_enum::UnknownCode { what: $what, value }),
                }
            }
        }

        impl $name {
            /// Every code, in declaration order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            /// The code's name, for people.
            pub fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $label, )+
                }
            }
            /// The name of the code `value`, or what is wrong with it, for people.
            pub fn describe(value: u8) -> std::borrow::Cow<'static, str> {
                match $name::try_from(value) {
                    Ok(code) => code.name().into(),
                    Err(unknown) => unknown.to_string().into(),
                }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    crate::wire_enum! {
        /// A test enum with a gap in its codes.
        pub enum Sample ("sample") {
            A = 0 => "a",
            B = 2 => "b",
        }
    }

    #[test]
    fn every_byte_decodes_to_its_code_or_is_refused() {
        for value in 0..=u8::MAX {
            match Sample::try_from(value) {
                Ok(code) => assert_eq!(code as u8, value),
                Err(e) => {
                    assert!(![0, 2].contains(&value), "{value} refused");
                    assert_eq!(e.to_string(), format!("sample code {value} is unknown"));
                }
            }
        }
        assert_eq!(Sample::ALL, &[Sample::A, Sample::B]);
        assert_eq!(Sample::B.name(), "b");
        assert_eq!(Sample::describe(2), "b");
        assert_eq!(Sample::describe(1), "sample code 1 is unknown");
    }
}
