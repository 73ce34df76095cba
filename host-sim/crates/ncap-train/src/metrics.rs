//! `metrics.csv` from one row type.
//!
//! Each trainer's metrics row is a plain serde struct (`es::MetricsRow`,
//! `PpoMetrics`, `DdpgMetrics`): the checkpoint stores the rows as JSON,
//! and this module writes the same struct as CSV. The header is the
//! struct's field names, in declaration order, read from its derived
//! `Deserialize`; each cell is its field's value. So a column is named
//! once, where the field is declared, and the CSV, the checkpoint and the
//! readers of `metrics.csv` cannot disagree about a column's place.
//!
//! Cells: integers and finite floats as Rust's `Display` writes them (the
//! shortest string that reads back to the same `f64`), NaN as `NaN` (the
//! checkpoint's `null`: a metric with nothing to average), and a field whose
//! name ends in `_seconds` to the millisecond (wall and CPU times).

use serde::de::{self, DeserializeOwned, Deserializer, Visitor};
use serde::ser::{self, Impossible, Serialize, SerializeStruct, Serializer};

/// A row type that does not fit the CSV (not a struct of numbers).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("metrics row: {0}")]
pub struct RowError(String);

impl ser::Error for RowError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        RowError(msg.to_string())
    }
}

impl de::Error for RowError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        RowError(msg.to_string())
    }
}

/// The CSV text of `rows`: the header line, then one line per row.
pub fn csv<R: Serialize + DeserializeOwned>(rows: &[R]) -> Result<String, RowError> {
    let mut s = header::<R>()?.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&cells(r)?.join(","));
        s.push('\n');
    }
    Ok(s)
}

/// The column names of `R`: its fields, in declaration order.
pub fn header<R: DeserializeOwned>() -> Result<Vec<&'static str>, RowError> {
    let mut names = FieldNames(None);
    // The derived `Deserialize` hands its field list to `deserialize_struct`,
    // which records it and stops: no value is ever read.
    let _ = R::deserialize(&mut names);
    names
        .0
        .map(|f| f.to_vec())
        .ok_or_else(|| RowError("the row type is not a struct".into()))
}

/// One row's cells.
pub fn cells<R: Serialize>(row: &R) -> Result<Vec<String>, RowError> {
    let mut out = Row(Vec::new());
    row.serialize(&mut out)?;
    Ok(out.0)
}

/// Records the field list `deserialize_struct` is given.
struct FieldNames(Option<&'static [&'static str]>);

impl<'de> Deserializer<'de> for &mut FieldNames {
    type Error = RowError;

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, RowError> {
        Err(RowError("the row type is not a struct".into()))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, RowError> {
        self.0 = Some(fields);
        Err(RowError("field names recorded".into()))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

/// Serializer methods that refuse what they are given, saying what it was
/// through `$refusal`.
macro_rules! refuse {
    ($refusal:ident -> $ok:ty; $($method:ident($($arg:ty),*) $what:literal;)*) => {
        $(fn $method(self, $(_: $arg),*) -> Result<$ok, RowError> {
            $refusal($what)
        })*
    };
}

/// Serializer methods that write a number as Rust's `Display` does.
macro_rules! displayed {
    ($($method:ident($ty:ty))*) => {
        $(fn $method(self, v: $ty) -> Result<String, RowError> {
            Ok(v.to_string())
        })*
    };
}

/// Collects a struct's cells.
struct Row(Vec<String>);

impl SerializeStruct for &mut Row {
    type Ok = ();
    type Error = RowError;

    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), RowError> {
        self.0.push(value.serialize(Cell {
            milliseconds: key.ends_with("_seconds"),
        })?);
        Ok(())
    }

    fn end(self) -> Result<(), RowError> {
        Ok(())
    }
}

/// Refuses anything but a struct, naming what it got.
fn not_a_struct<T>(what: &str) -> Result<T, RowError> {
    Err(RowError(format!("a row must be a struct, not {what}")))
}

impl<'a> Serializer for &'a mut Row {
    type Ok = ();
    type Error = RowError;
    type SerializeSeq = Impossible<(), RowError>;
    type SerializeTuple = Impossible<(), RowError>;
    type SerializeTupleStruct = Impossible<(), RowError>;
    type SerializeTupleVariant = Impossible<(), RowError>;
    type SerializeMap = Impossible<(), RowError>;
    type SerializeStruct = &'a mut Row;
    type SerializeStructVariant = Impossible<(), RowError>;

    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, RowError> {
        Ok(self)
    }

    refuse! {
        not_a_struct -> ();
        serialize_bool(bool) "a bool";
        serialize_i8(i8) "a number";
        serialize_i16(i16) "a number";
        serialize_i32(i32) "a number";
        serialize_i64(i64) "a number";
        serialize_u8(u8) "a number";
        serialize_u16(u16) "a number";
        serialize_u32(u32) "a number";
        serialize_u64(u64) "a number";
        serialize_f32(f32) "a number";
        serialize_f64(f64) "a number";
        serialize_char(char) "a char";
        serialize_str(&str) "a string";
        serialize_bytes(&[u8]) "bytes";
        serialize_none() "an option";
        serialize_unit() "a unit";
        serialize_unit_struct(&'static str) "a unit struct";
        serialize_unit_variant(&'static str, u32, &'static str) "an enum";
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), RowError> {
        not_a_struct("an option")
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<(), RowError> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), RowError> {
        not_a_struct("an enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, RowError> {
        not_a_struct("a sequence")
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, RowError> {
        not_a_struct("a tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, RowError> {
        not_a_struct("a tuple")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, RowError> {
        not_a_struct("an enum")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, RowError> {
        not_a_struct("a map")
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, RowError> {
        not_a_struct("an enum")
    }
}

/// One cell: a number, written as `metrics.csv` has always written it.
struct Cell {
    /// A wall time: three decimals.
    milliseconds: bool,
}

/// Refuses a field that is not a number, naming what it is.
fn not_a_number(what: &str) -> Result<String, RowError> {
    Err(RowError(format!("a field must be a number, not {what}")))
}

impl Serializer for Cell {
    type Ok = String;
    type Error = RowError;
    type SerializeSeq = Impossible<String, RowError>;
    type SerializeTuple = Impossible<String, RowError>;
    type SerializeTupleStruct = Impossible<String, RowError>;
    type SerializeTupleVariant = Impossible<String, RowError>;
    type SerializeMap = Impossible<String, RowError>;
    type SerializeStruct = Impossible<String, RowError>;
    type SerializeStructVariant = Impossible<String, RowError>;

    fn serialize_f64(self, v: f64) -> Result<String, RowError> {
        Ok(if self.milliseconds {
            format!("{v:.3}")
        } else {
            v.to_string()
        })
    }
    displayed! {
        serialize_f32(f32) serialize_u64(u64) serialize_u32(u32) serialize_u16(u16)
        serialize_u8(u8) serialize_i64(i64) serialize_i32(i32) serialize_i16(i16)
        serialize_i8(i8)
    }
    /// `run::nan_as_null` writes NaN as none.
    fn serialize_none(self) -> Result<String, RowError> {
        Ok(f64::NAN.to_string())
    }
    fn serialize_some<T: ?Sized + Serialize>(self, value: &T) -> Result<String, RowError> {
        value.serialize(self)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        value: &T,
    ) -> Result<String, RowError> {
        value.serialize(self)
    }
    refuse! {
        not_a_number -> String;
        serialize_bool(bool) "a bool";
        serialize_char(char) "a char";
        serialize_str(&str) "a string";
        serialize_bytes(&[u8]) "bytes";
        serialize_unit() "a unit";
        serialize_unit_struct(&'static str) "a unit struct";
        serialize_unit_variant(&'static str, u32, &'static str) "an enum";
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<String, RowError> {
        not_a_number("an enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, RowError> {
        Err(RowError("a field must be a number, not a sequence".into()))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, RowError> {
        Err(RowError("a field must be a number, not a tuple".into()))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, RowError> {
        Err(RowError("a field must be a number, not a tuple".into()))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, RowError> {
        Err(RowError("a field must be a number, not an enum".into()))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, RowError> {
        Err(RowError("a field must be a number, not a map".into()))
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStruct, RowError> {
        Err(RowError("a field must be a number, not a struct".into()))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, RowError> {
        Err(RowError("a field must be a number, not an enum".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize)]
    struct Example {
        env_steps: u64,
        wall_seconds: f64,
        eval_return: f64,
        #[serde(with = "crate::run::nan_as_null")]
        train_return: f64,
        unstable: usize,
    }

    #[test]
    fn header_and_cells_follow_the_fields() {
        let rows = [
            Example {
                env_steps: 2000,
                wall_seconds: 1.23456,
                eval_return: 0.1 + 0.2,
                train_return: f64::NAN,
                unstable: 3,
            },
            Example {
                env_steps: 4000,
                wall_seconds: 2.0,
                eval_return: -1e-7,
                train_return: 250.5,
                unstable: 0,
            },
        ];
        assert_eq!(
            csv(&rows).unwrap(),
            "env_steps,wall_seconds,eval_return,train_return,unstable\n\
             2000,1.235,0.30000000000000004,NaN,3\n\
             4000,2.000,-0.0000001,250.5,0\n"
        );
    }

    #[test]
    fn an_empty_table_still_has_its_header() {
        assert_eq!(
            csv::<Example>(&[]).unwrap(),
            "env_steps,wall_seconds,eval_return,train_return,unstable\n"
        );
    }

    #[test]
    fn rows_that_are_not_structs_of_numbers_are_refused() {
        #[derive(Serialize, Deserialize)]
        struct Named {
            name: String,
        }
        let e = cells(&Named { name: "x".into() }).unwrap_err();
        assert!(e.to_string().contains("not a string"), "{e}");
        assert!(cells(&3u64)
            .unwrap_err()
            .to_string()
            .contains("not a number"));
        assert!(header::<u64>().is_err());
    }
}
