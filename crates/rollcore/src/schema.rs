//! The parameter schema: every field of `VehicleParams`, `MpcTuning` and `EstimatorTuning`
//! described once, next to the struct (`T::FIELDS`), with its kind, unit, group and a one-line
//! description, and read or set through one [`Value`]. The interfaces take every field through
//! it — the Python bindings and dataclasses, the C API's check of a caller's struct, the FMU's
//! variable table, the TOML tables — so a new field is written in `params.rs` (or
//! `estimator.rs`) and nowhere else.

use crate::error::{RollError, Result};

/// A field's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    Real(f64),
    Int(i64),
    Bool(bool),
    /// One of the field's choices, by name.
    Choice(&'a str),
}

/// What a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An f64.
    Real,
    /// A count (usize or u32): never negative.
    Int,
    /// A bool (C: `bool`, one byte, 0 or 1).
    Bool,
    /// One of a few named choices: an enum, `#[repr(i32)]`, whose codes are the choices' indices.
    Choice(&'static [&'static str]),
}

/// A type a field may have.
pub trait FieldValue: Copy + 'static {
    const KIND: Kind;
    fn value(self) -> Value<'static>;
    /// None: a value of another kind, a negative or too large count, an unknown choice.
    fn from_value(v: Value<'_>) -> Option<Self>;
}

impl FieldValue for f64 {
    const KIND: Kind = Kind::Real;
    fn value(self) -> Value<'static> {
        Value::Real(self)
    }
    fn from_value(v: Value<'_>) -> Option<Self> {
        match v {
            Value::Real(x) => Some(x),
            _ => None,
        }
    }
}

/// The counts: an `Int`, never negative, within the type's range.
macro_rules! count_value {
    ($($t:ty),*) => {$(
        impl FieldValue for $t {
            const KIND: Kind = Kind::Int;
            fn value(self) -> Value<'static> {
                Value::Int(self as i64)
            }
            fn from_value(v: Value<'_>) -> Option<Self> {
                match v {
                    Value::Int(i) => <$t>::try_from(i).ok(),
                    _ => None,
                }
            }
        }
    )*};
}
count_value!(usize, u32);

impl FieldValue for bool {
    const KIND: Kind = Kind::Bool;
    fn value(self) -> Value<'static> {
        Value::Bool(self)
    }
    fn from_value(v: Value<'_>) -> Option<Self> {
        match v {
            Value::Bool(b) => Some(b),
            _ => None,
        }
    }
}

/// One field of a parameter set `T`: its name (the field, the TOML key, the Python attribute,
/// the C struct's member), unit (FMI's ASCII spelling, "" when dimensionless or a count), group
/// (what it belongs to, e.g. "table2" for the paper's Table 2), a one-line description, its kind,
/// its byte offset in `T` (`#[repr(C)]`; the C API checks a caller's Bool and Choice bytes there
/// before it reads the struct), and access.
#[derive(Clone, Copy)]
pub struct Field<T: 'static> {
    pub name: &'static str,
    pub unit: &'static str,
    pub group: &'static str,
    pub description: &'static str,
    pub kind: Kind,
    pub offset: usize,
    #[doc(hidden)]
    pub get_fn: fn(&T) -> Value<'static>,
    #[doc(hidden)]
    pub set_fn: fn(&mut T, Value<'_>) -> bool,
}

impl<T> Field<T> {
    pub fn get(&self, p: &T) -> Value<'static> {
        (self.get_fn)(p)
    }

    /// Sets the field; a value of another kind, a negative count or an unknown choice is an
    /// `InvalidParameter` naming the field (the range checks are `validate`'s).
    pub fn set(&self, p: &mut T, v: Value<'_>) -> Result<()> {
        if (self.set_fn)(p, v) {
            return Ok(());
        }
        let (value, reason) = match (v, self.kind) {
            (Value::Real(x), Kind::Real) => (x, "must be a number"),
            (Value::Int(i), Kind::Int) => (i as f64, "must be a count >= 0"),
            (Value::Choice(_), Kind::Choice(_)) => (f64::NAN, "must be one of its choices"),
            (_, Kind::Real) => (f64::NAN, "must be a number"),
            (_, Kind::Int) => (f64::NAN, "must be an integer"),
            (_, Kind::Bool) => (f64::NAN, "must be true or false"),
            (_, Kind::Choice(_)) => (f64::NAN, "must be one of its choices (a string)"),
        };
        Err(RollError::InvalidParameter { field: self.name, value, reason })
    }
}

#[doc(hidden)]
pub const fn kind_of<T, V: FieldValue>(_: fn(&T) -> V) -> Kind {
    V::KIND
}

/// `T::FIELDS` from one list, in the struct's order (`name: group, unit, description;` per field); the
/// pattern after it stops compiling when a field of the struct is missing from the list, and a
/// test per struct keeps the order (`in_struct_order`).
macro_rules! fields {
    ($ty:ident { $($f:ident: $group:literal, $unit:literal, $desc:literal;)* }) => {
        impl $ty {
            /// Every field, in the struct's order (`crate::schema`).
            pub const FIELDS: &'static [$crate::schema::Field<$ty>] = &[$($crate::schema::Field {
                name: stringify!($f),
                unit: $unit,
                group: $group,
                description: $desc,
                kind: $crate::schema::kind_of(|p: &$ty| p.$f),
                offset: core::mem::offset_of!($ty, $f),
                get_fn: |p: &$ty| $crate::schema::FieldValue::value(p.$f),
                set_fn: |p: &mut $ty, v: $crate::schema::Value<'_>| match $crate::schema::FieldValue::from_value(v) {
                    Some(x) => {
                        p.$f = x;
                        true
                    }
                    None => false,
                },
            }),*];

            /// The field named `name`.
            pub fn field(name: &str) -> Option<&'static $crate::schema::Field<$ty>> {
                Self::FIELDS.iter().find(|f| f.name == name)
            }
        }
        const _: fn($ty) = |p: $ty| {
            let $ty { $($f: _),* } = p;
        };
    };
}
pub(crate) use fields;

/// The names of a choice enum (`#[repr(i32)]`, written plainly so that cbindgen sees it), in
/// its order: `NAMES`, `as_str`, `parse` and its `FieldValue`. The match after it stops compiling
/// when a variant is missing; the assertion when the list's order is not the enum's.
macro_rules! choices {
    ($ty:ident { $($v:ident = $s:literal,)* }) => {
        impl $ty {
            /// The choices' names; a choice's C code is its index here.
            pub const NAMES: &'static [&'static str] = &[$($s),*];
            const ALL: &'static [$ty] = &[$($ty::$v),*];

            pub fn as_str(&self) -> &'static str {
                Self::NAMES[*self as usize]
            }

            pub fn parse(s: &str) -> Option<Self> {
                Self::NAMES.iter().position(|n| *n == s).map(|i| Self::ALL[i])
            }
        }
        impl $crate::schema::FieldValue for $ty {
            const KIND: $crate::schema::Kind = $crate::schema::Kind::Choice($ty::NAMES);
            fn value(self) -> $crate::schema::Value<'static> {
                $crate::schema::Value::Choice(self.as_str())
            }
            fn from_value(v: $crate::schema::Value<'_>) -> Option<Self> {
                match v {
                    $crate::schema::Value::Choice(s) => $ty::parse(s),
                    _ => None,
                }
            }
        }
        const _: fn($ty) = |x: $ty| match x {
            $($ty::$v => ()),*
        };
        const _: () = {
            let mut i = 0;
            while i < $ty::ALL.len() {
                assert!($ty::ALL[i] as usize == i, "choices! must list the variants in the enum's order");
                i += 1;
            }
        };
    };
}
pub(crate) use choices;

/// Checks the Bool and Choice fields of a `T` whose bytes come from outside Rust (the C API)
/// before they are read as a `T`: a bool byte other than 0/1 or a choice code outside its list
/// would be undefined behaviour in Rust. Names the first bad field.
///
/// # Safety
/// `p` points at `size_of::<T>()` readable bytes, the fields' bytes initialised.
pub unsafe fn check_raw<T>(p: *const T, fields: &[Field<T>]) -> Result<()> {
    let base = p.cast::<u8>();
    for f in fields {
        let bad = match f.kind {
            Kind::Bool => {
                let b = unsafe { base.add(f.offset).read() };
                (b > 1).then_some(b as f64)
            }
            Kind::Choice(names) => {
                let c = unsafe { base.add(f.offset).cast::<i32>().read_unaligned() };
                (c < 0 || c as usize >= names.len()).then_some(c as f64)
            }
            Kind::Real | Kind::Int => None,
        };
        if let Some(value) = bad {
            let reason = if f.kind == Kind::Bool { "must be 0 or 1" } else { "is not one of its codes" };
            return Err(RollError::InvalidParameter { field: f.name, value, reason });
        }
    }
    Ok(())
}
