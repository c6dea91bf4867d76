//! CSV of any `Serialize` struct of scalars: a trace ([`Sample`], [`HopSample`]) or the
//! Fig. 3 grid ([`SweepPoint`]).
//!
//! The columns are the struct's serde fields in declaration order, a nested struct's
//! fields inline (a [`HopSample`] row is its [`Sample`]'s columns, then `phase`,
//! `height`, `body_velocity`). Each name gets its SI unit from [`column()`]
//! (`time` -> `time_s`). Floats are written as Rust's `Display` prints them (the shortest
//! text that parses back to the same `f64`, no exponent), bools as `true`/`false`, unit
//! enum variants by their serde name.
//!
//! [`Sample`]: crate::sim::outcome::Sample
//! [`HopSample`]: crate::sim::outcome::HopSample
//! [`SweepPoint`]: crate::scenario::optimize::SweepPoint

use std::fmt::Display;
use std::path::Path;

use serde::ser::{self, Impossible, Serialize, SerializeStruct, Serializer};

/// The column of serde field `field`: the name, then `_` and its SI unit when it has one.
pub fn column(field: &str) -> String {
    let unit = match field {
        "time" | "separation_time" => "s",
        "p_supply" | "p_tank" | "p_a" | "p_b" | "p_gas" | "precharge" => "Pa",
        "q_valve" | "q_accumulator" | "q_a" | "q_b" => "m3_per_s",
        "gas_volume" | "volume" => "m3",
        "position" | "height" => "m",
        "velocity" | "body_velocity" | "takeoff_velocity" => "m_per_s",
        "acceleration" => "m_per_s2",
        "force" => "N",
        "power" => "W",
        "kinetic_energy" => "J",
        // valve_opening, work_amplification (-), flags, phase, end_reason
        _ => "",
    };
    if unit.is_empty() {
        field.to_string()
    } else {
        format!("{field}_{unit}")
    }
}

/// Writes `rows` to `w`: the header from the first row's fields, then one record per row.
/// No rows, no header.
pub fn write<W: std::io::Write, T: Serialize>(w: W, rows: &[T]) -> Result<(), ::csv::Error> {
    let mut w = ::csv::Writer::from_writer(w);
    write_rows(&mut w, rows)
}

/// [`write()`] into a new file at `path`; the error names the file.
pub fn write_file<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), String> {
    let err = |e: ::csv::Error| format!("cannot write {}: {e}", path.display());
    let mut w = ::csv::Writer::from_path(path).map_err(err)?;
    write_rows(&mut w, rows).map_err(err)
}

fn write_rows<W: std::io::Write, T: Serialize>(
    w: &mut ::csv::Writer<W>,
    rows: &[T],
) -> Result<(), ::csv::Error> {
    for (k, row) in rows.iter().enumerate() {
        let r = Record::of(row)?;
        if k == 0 {
            w.write_record(r.names.iter().map(|n| column(n)))?;
        }
        w.write_record(&r.values)?;
    }
    w.flush()?;
    Ok(())
}

/// One row flattened: field names and their values as text.
#[derive(Debug, Default)]
struct Record {
    names: Vec<&'static str>,
    values: Vec<String>,
}

impl Record {
    fn of<T: Serialize>(row: &T) -> Result<Self, ::csv::Error> {
        let mut r = Record::default();
        row.serialize(Field {
            record: &mut r,
            name: "",
        })
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))?;
        Ok(r)
    }
}

/// A row that is not a struct of scalars.
#[derive(Debug)]
struct Unsupported(String);

impl Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CSV row: {}", self.0)
    }
}
impl std::error::Error for Unsupported {}
impl ser::Error for Unsupported {
    fn custom<M: Display>(msg: M) -> Self {
        Unsupported(msg.to_string())
    }
}

/// Serializes one value as field `name` of the record; a struct adds its fields.
struct Field<'a> {
    record: &'a mut Record,
    name: &'static str,
}

impl Field<'_> {
    fn push(self, value: impl Display) -> Result<(), Unsupported> {
        self.record.names.push(self.name);
        self.record.values.push(value.to_string());
        Ok(())
    }
    fn unsupported<T>(self, what: &str) -> Result<T, Unsupported> {
        Err(Unsupported(format!("field '{}' is {what}", self.name)))
    }
}

/// Scalars as their `Display` text.
macro_rules! scalars {
    ($($f:ident: $t:ty),*) => {$(
        fn $f(self, v: $t) -> Result<(), Unsupported> {
            self.push(v)
        }
    )*};
}

impl<'a> Serializer for Field<'a> {
    type Ok = ();
    type Error = Unsupported;
    type SerializeSeq = Impossible<(), Unsupported>;
    type SerializeTuple = Impossible<(), Unsupported>;
    type SerializeTupleStruct = Impossible<(), Unsupported>;
    type SerializeTupleVariant = Impossible<(), Unsupported>;
    type SerializeMap = Impossible<(), Unsupported>;
    type SerializeStruct = Self;
    type SerializeStructVariant = Impossible<(), Unsupported>;

    scalars!(
        serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
        serialize_u64: u64, serialize_f32: f32, serialize_f64: f64, serialize_char: char,
        serialize_str: &str
    );

    fn serialize_bytes(self, _: &[u8]) -> Result<(), Unsupported> {
        self.unsupported("bytes")
    }
    fn serialize_none(self) -> Result<(), Unsupported> {
        self.push("")
    }
    fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<(), Unsupported> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Unsupported> {
        self.push("")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Unsupported> {
        self.push("")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<(), Unsupported> {
        self.push(variant)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<(), Unsupported> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), Unsupported> {
        self.unsupported("an enum variant with data")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Unsupported> {
        self.unsupported("a sequence")
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Unsupported> {
        self.unsupported("a tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Unsupported> {
        self.unsupported("a tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Unsupported> {
        self.unsupported("an enum variant with data")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
        self.unsupported("a map")
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Unsupported> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Unsupported> {
        self.unsupported("an enum variant with data")
    }
}

impl SerializeStruct for Field<'_> {
    type Ok = ();
    type Error = Unsupported;

    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), Unsupported> {
        value.serialize(Field {
            record: self.record,
            name: key,
        })
    }
    fn end(self) -> Result<(), Unsupported> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::actuator::ActuatorParams;
    use crate::scenario::jump::simulate;
    use crate::scenario::optimize::SweepPoint;
    use crate::sim::options::SimOptions;
    use crate::sim::outcome::{EndReason, Sample};
    use crate::sim::outcome::{HopSample, Phase};

    fn text<T: Serialize>(rows: &[T]) -> String {
        let mut out = Vec::new();
        write(&mut out, rows).unwrap();
        String::from_utf8(out).unwrap()
    }

    const SAMPLE_HEADER: &str = "time_s,p_supply_Pa,p_tank_Pa,p_a_Pa,p_b_Pa,p_gas_Pa,\
        q_valve_m3_per_s,q_accumulator_m3_per_s,q_a_m3_per_s,q_b_m3_per_s,gas_volume_m3,\
        position_m,velocity_m_per_s,acceleration_m_per_s2,force_N,power_W,valve_opening,\
        in_contact,accumulator_holding";

    /// A jump's trace: the header in SI units, and every row parses back to its sample.
    #[test]
    fn trace_parses_back_to_the_samples() {
        let jump = simulate(
            &ActuatorParams::default(),
            &SimOptions::default().with_rate(1000.0),
        )
        .unwrap()
        .samples();
        assert!(jump.len() > 10);
        let text = text(&jump);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(SAMPLE_HEADER));
        for (line, s) in lines.zip(&jump) {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 19);
            let num = |k: usize| f[k].parse::<f64>().unwrap();
            assert_eq!(num(0), s.time);
            assert_eq!(num(3), s.p_a);
            assert_eq!(num(5), s.p_gas);
            assert_eq!(num(11), s.position);
            assert_eq!(num(12), s.velocity);
            assert_eq!(num(15), s.power);
            assert_eq!(f[17], s.in_contact.to_string());
            assert_eq!(f[18], s.accumulator_holding.to_string());
        }
        assert_eq!(text.lines().count(), 1 + jump.len());
    }

    /// A hop sample is its sample's columns, then the leg's; numbers as `Display` prints
    /// them (no exponent), as the CLI has always written them.
    #[test]
    fn hop_rows_inline_the_sample() {
        let s = Sample {
            time: 1e-3,
            p_supply: 21e6,
            p_tank: 0.0,
            p_a: 9.23e6,
            p_b: 1.5e5,
            p_gas: 9.5e6,
            q_valve: 2.5e-4,
            q_accumulator: -1e-5,
            q_a: 3e-4,
            q_b: -1e-4,
            gas_volume: 4e-5,
            position: 0.0125,
            velocity: 0.75,
            acceleration: 120.5,
            force: 2.5e4,
            power: 18750.0,
            valve_opening: 1.0,
            in_contact: true,
            accumulator_holding: false,
        };
        let h = HopSample {
            sample: s,
            phase: Phase::Landing,
            height: 0.03,
            body_velocity: -0.5,
        };
        assert_eq!(
            text(&[h]),
            format!(
                "{SAMPLE_HEADER},phase,height_m,body_velocity_m_per_s\n\
                 0.001,21000000,0,9230000,150000,9500000,0.00025,-0.00001,0.0003,-0.0001,\
                 0.00004,0.0125,0.75,120.5,25000,18750,1,true,false,landing,0.03,-0.5\n"
            )
        );
    }

    #[test]
    fn sweep_grid_columns() {
        let p = SweepPoint {
            volume: 4e-5,
            precharge: 9.23e6,
            kinetic_energy: 132.5,
            takeoff_velocity: 1.15,
            work_amplification: 1.6,
            end_reason: EndReason::StrokeEnd,
            separation_time: 0.07,
        };
        assert_eq!(
            text(&[p, p]),
            "volume_m3,precharge_Pa,kinetic_energy_J,takeoff_velocity_m_per_s,\
             work_amplification,end_reason,separation_time_s\n\
             0.00004,9230000,132.5,1.15,1.6,stroke_end,0.07\n\
             0.00004,9230000,132.5,1.15,1.6,stroke_end,0.07\n"
        );
        assert_eq!(text::<SweepPoint>(&[]), "");
    }

    #[test]
    fn rows_that_are_not_flat_are_refused() {
        #[derive(serde::Serialize)]
        struct Listy {
            xs: Vec<f64>,
        }
        let mut out = Vec::new();
        let err = write(&mut out, &[Listy { xs: vec![1.0] }]).unwrap_err();
        assert!(
            err.to_string().contains("field 'xs' is a sequence"),
            "{err}"
        );
    }
}
