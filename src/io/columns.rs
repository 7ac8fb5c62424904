//! Column tables: each particle file type (`snapshot.rs`, `checkpoint.rs`)
//! lists the datasets of its `/particles` group once, as a table of
//! [`Column`]s (name, width, element type, unit), in the order they are
//! written. Writing, reading, `dropmpi verify`, the XDMF sidecars and the
//! records that carry a particle's values to the rank writing its row all
//! follow the table: a column's place in a record is computed from the
//! widths before it, never written by hand.
//!
//! To add a column to a file type: add it to the file type's table and give
//! it a source (`push_field` here for a particle field of the same name,
//! or the file type's own push for a derived value).

use super::checksum::Bits;
use super::hdf5::{dataset_rows, write_column, Block};
use crate::domain::slabs::{id_block, id_block_owner};
use crate::domain::Domain;
use crate::particles::{Kind, Particles};
use std::path::Path;

/// How many values a column holds per particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// One value: a dataset of shape `[n]`.
    One,
    /// A vector of D values: shape `[n, D]`.
    D,
    /// A D x D tensor, row-major: shape `[n, D*D]`.
    DD,
}

impl Width {
    /// The number of values per particle in `dimension` dimensions.
    pub const fn get(self, dimension: usize) -> usize {
        match self {
            Width::One => 1,
            Width::D => dimension,
            Width::DD => dimension * dimension,
        }
    }
}

/// The element type of a column's dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Element {
    U64,
    U8,
    I32,
    F64,
}

impl Element {
    /// The XDMF `NumberType` and `Precision` (bytes) of the element.
    pub const fn xdmf(self) -> (&'static str, usize) {
        match self {
            Element::U64 => ("UInt", 8),
            Element::U8 => ("UChar", 1),
            Element::I32 => ("Int", 4),
            Element::F64 => ("Float", 8),
        }
    }
}

/// The SI unit of a reduced quantity that the length and time units fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Si {
    /// m: one reduced length.
    Length,
    /// m/s: length / time.
    Velocity,
    /// J/kg: (length / time)^2.
    EnergyPerMass,
}

impl Si {
    /// One reduced unit in SI, with `l` metres and `t` seconds per reduced
    /// length and time.
    fn value(self, l: f64, t: f64) -> String {
        match self {
            Si::Length => format!("{l:e} m"),
            Si::Velocity => format!("{:e} m/s", l / t),
            Si::EnergyPerMass => format!("{:e} J/kg", (l / t) * (l / t)),
        }
    }
}

/// What a column's `unit` text says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// "none": ids and indices.
    None,
    /// "none; " and the kind code table (`Kind::code_list`).
    KindCodes,
    /// A reduced quantity whose SI value the length and time alone do not fix.
    Reduced(&'static str),
    /// A reduced quantity; with `[units]` its text adds "; 1 = " and the SI value.
    Scaled(&'static str, Si),
}

impl Unit {
    /// The `unit` text; `scales` are the metres and seconds per reduced
    /// length and time when the scene has `[units]`.
    pub fn text(self, scales: Option<(f64, f64)>) -> String {
        let (base, si) = match self {
            Unit::None => ("none".to_string(), None),
            Unit::KindCodes => (format!("none; {}", Kind::code_list()), None),
            Unit::Reduced(base) => (base.to_string(), None),
            Unit::Scaled(base, si) => (base.to_string(), scales.map(|(l, t)| si.value(l, t))),
        };
        match si {
            Some(si) => format!("{base}; 1 = {si}"),
            None => base,
        }
    }
}

/// One dataset `particles/NAME` of a file type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    pub name: &'static str,
    pub width: Width,
    pub element: Element,
    pub unit: Unit,
}

impl Column {
    /// A column of one `f64` per particle.
    pub const fn scalar(name: &'static str, unit: Unit) -> Self {
        Self {
            name,
            width: Width::One,
            element: Element::F64,
            unit,
        }
    }

    /// A column of a D-vector of `f64` per particle.
    pub const fn vector(name: &'static str, unit: Unit) -> Self {
        Self {
            name,
            width: Width::D,
            element: Element::F64,
            unit,
        }
    }
}

/// The global id: the first column of every table (row k is particle k).
pub const ID: Column = Column {
    name: "id",
    width: Width::One,
    element: Element::U64,
    unit: Unit::None,
};
/// The particle kind, as its code (`Kind::code`).
pub const KIND: Column = Column {
    name: "kind",
    width: Width::One,
    element: Element::U8,
    unit: Unit::KindCodes,
};
/// The index of the drop the particle came from (-1: wall).
pub const ORIGIN: Column = Column {
    name: "origin",
    width: Width::One,
    element: Element::I32,
    unit: Unit::None,
};
pub const POSITION: Column = Column::vector("position", Unit::Scaled("reduced length", Si::Length));
pub const VELOCITY: Column = Column::vector("velocity", Unit::Scaled("reduced velocity", Si::Velocity));
pub const INTERNAL_ENERGY: Column = Column::scalar(
    "internal_energy",
    Unit::Scaled("reduced energy per mass", Si::EnergyPerMass),
);

/// The names of a table's columns, in order.
pub const fn names<const N: usize>(table: &[Column; N]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut k = 0;
    while k < N {
        out[k] = table[k].name;
        k += 1;
    }
    out
}

/// Values per particle in a record of `table`: the sum of its widths.
pub const fn record_len(table: &[Column], dimension: usize) -> usize {
    let mut len = 0;
    let mut k = 0;
    while k < table.len() {
        len += table[k].width.get(dimension);
        k += 1;
    }
    len
}

/// Where column `name` starts in a record of `table`: the widths before it.
pub fn offset(table: &[Column], name: &str, dimension: usize) -> usize {
    let k = table
        .iter()
        .position(|c| c.name == name)
        .unwrap_or_else(|| panic!("no column '{name}' in the table"));
    record_len(&table[..k], dimension)
}

/// Push particle `i`'s values of the column `name` that is the particle
/// field of that name, as a record carries them (`Value`); false if no
/// field has that name.
pub(crate) fn push_field<const D: usize>(p: &Particles<D>, name: &str, i: usize, rec: &mut Vec<f64>) -> bool {
    match name {
        "kind" => rec.push(f64::from(p.kind[i].code())),
        "origin" => rec.push(f64::from(p.origin[i])),
        "mass" => rec.push(p.mass[i]),
        "position" => rec.extend_from_slice(p.position[i].as_slice()),
        "velocity" => rec.extend_from_slice(p.velocity[i].as_slice()),
        "internal_energy" => rec.push(p.internal_energy[i]),
        "acceleration" => rec.extend_from_slice(p.acceleration[i].as_slice()),
        "energy_rate" => rec.push(p.energy_rate[i]),
        "density" => rec.push(p.density[i]),
        "temperature" => rec.push(p.temperature[i]),
        _ => return false,
    }
    true
}

/// A column's values, as their element type.
pub(crate) enum Values {
    U64(Vec<u64>),
    U8(Vec<u8>),
    I32(Vec<i32>),
    F64(Vec<f64>),
}

/// A Rust type of an `Element`. Records carry every value as an `f64`,
/// exactly: an id as its bits (`f64::from_bits`), a `u8` or `i32` as the
/// number itself.
pub(crate) trait Value: hdf5::H5Type + Bits {
    const ELEMENT: Element;
    fn from_record(x: f64) -> Self;
    fn from_values(values: Values) -> Option<Vec<Self>>;
}

macro_rules! value {
    ($t:ty, $variant:ident, $x:ident => $from:expr) => {
        impl Value for $t {
            const ELEMENT: Element = Element::$variant;
            fn from_record($x: f64) -> Self {
                $from
            }
            fn from_values(values: Values) -> Option<Vec<Self>> {
                match values {
                    Values::$variant(v) => Some(v),
                    _ => None,
                }
            }
        }
    };
}

value!(u64, U64, x => x.to_bits());
value!(u8, U8, x => x as u8);
value!(i32, I32, x => x as i32);
value!(f64, F64, x => x);

/// The rows of a table one rank writes, in global-id order: a contiguous
/// block of ids (`id_block`), so that each rank writes one slab of every
/// dataset and nobody gathers all particles.
pub(crate) struct IdRows {
    /// First row (= first id) of the block and the total row count.
    pub offset: usize,
    pub n_total: usize,
    table: &'static [Column],
    dimension: usize,
    /// One record of `table` per row (`record_len` values), rows in id order.
    records: Vec<f64>,
}

impl IdRows {
    /// The block's values of `column`, row-major, as its element type.
    pub fn column<T: Value>(&self, column: &Column) -> Vec<T> {
        debug_assert_eq!(T::ELEMENT, column.element, "particles/{}", column.name);
        let first = offset(self.table, column.name, self.dimension);
        let width = column.width.get(self.dimension);
        self.records
            .chunks_exact(record_len(self.table, self.dimension))
            .flat_map(|r| r[first..first + width].iter().map(|&x| T::from_record(x)))
            .collect()
    }
}

/// Send every owned particle's record of `table` to the rank that writes
/// its row, and check that the ids are 0..N exactly once. The record is
/// the id, then what `push(column, i, rec)` pushes for each further column
/// of the table (its width in values, as `Value` describes).
pub(crate) fn rows_by_id<const D: usize>(
    domain: &Domain,
    p: &Particles<D>,
    table: &'static [Column],
    push: impl Fn(&Column, usize, &mut Vec<f64>),
) -> Result<IdRows, String> {
    assert_eq!(table.first(), Some(&ID), "the first column of a table is the id");
    let len = record_len(table, D);
    let n_total = domain.global_sum_u64(p.n_owned as u64);
    let ranks = domain.size as usize;
    let mut out = vec![Vec::new(); ranks];
    let mut local = Vec::new();
    for i in 0..p.n_owned {
        let writer = id_block_owner(n_total, ranks, p.id[i]);
        let rec = if writer == domain.rank as usize {
            &mut local
        } else {
            &mut out[writer]
        };
        rec.push(f64::from_bits(p.id[i]));
        for column in &table[1..] {
            let before = rec.len();
            push(column, i, rec);
            debug_assert_eq!(rec.len() - before, column.width.get(D), "particles/{}", column.name);
        }
    }
    let mut all = domain.exchange(&out, None);
    all.extend_from_slice(&local);
    let mut records: Vec<&[f64]> = all.chunks_exact(len).collect();
    records.sort_unstable_by_key(|r| r[0].to_bits());
    let block = id_block(n_total, ranks, domain.rank as usize);
    let expected = (block.end - block.start) as usize;
    let mut values = Vec::with_capacity(expected * len);
    for (k, r) in records.iter().enumerate() {
        let id = r[0].to_bits();
        if id != block.start + k as u64 {
            return Err(format!(
                "rank {}: the particle ids are not 0..{n_total} exactly once (expected id {} in row {}, found {id})",
                domain.rank,
                block.start + k as u64,
                block.start + k as u64
            ));
        }
        values.extend_from_slice(r);
    }
    if records.len() != expected {
        return Err(format!(
            "rank {}: {} rows arrived for the id block {block:?} of {expected}",
            domain.rank,
            records.len()
        ));
    }
    Ok(IdRows {
        offset: block.start as usize,
        n_total: n_total as usize,
        table,
        dimension: D,
        records: values,
    })
}

/// Write every column of the rows' table into `group`, collectively and in
/// table order, each with its checksum (`hdf5::write_column`). Returns the
/// datasets, in table order.
pub(crate) fn write_table(domain: &Domain, group: &hdf5::Group, rows: &IdRows) -> hdf5::Result<Vec<hdf5::Dataset>> {
    let (n, at) = (rows.n_total, rows.offset);
    rows.table
        .iter()
        .map(|c| {
            let width = c.width.get(rows.dimension);
            match c.element {
                Element::U64 => write_column(domain, group, c.name, n, at, &rows.column::<u64>(c), width),
                Element::U8 => write_column(domain, group, c.name, n, at, &rows.column::<u8>(c), width),
                Element::I32 => write_column(domain, group, c.name, n, at, &rows.column::<i32>(c), width),
                Element::F64 => write_column(domain, group, c.name, n, at, &rows.column::<f64>(c), width),
            }
        })
        .collect()
}

/// This rank's id block of column `column` of a file, with its shape
/// checked (N rows when `n` is given), and its checksum when `checked`
/// (`hdf5::dataset_rows`; collective).
pub(crate) fn read_column_block<T: Value>(
    domain: &Domain,
    file: &hdf5::File,
    path: &Path,
    column: &Column,
    dimension: usize,
    checked: bool,
    n: Option<usize>,
) -> Result<Block<T>, String> {
    debug_assert_eq!(T::ELEMENT, column.element, "particles/{}", column.name);
    dataset_rows::<T>(domain, file, path, column.name, column.width.get(dimension), checked, n)
}

/// Column `column` of a file, read whole with its shape checked, and its
/// checksum when `checked`.
pub(crate) fn read_column<T: Value>(
    file: &hdf5::File,
    path: &Path,
    column: &Column,
    dimension: usize,
    checked: bool,
) -> Result<Vec<T>, String> {
    read_column_block(&Domain::serial(), file, path, column, dimension, checked, None).map(|b| b.values)
}

fn read_values(
    domain: &Domain,
    file: &hdf5::File,
    path: &Path,
    column: &Column,
    dimension: usize,
    checked: bool,
    n: usize,
) -> Result<Values, String> {
    let n = Some(n);
    Ok(match column.element {
        Element::U64 => Values::U64(read_column_block(domain, file, path, column, dimension, checked, n)?.values),
        Element::U8 => Values::U8(read_column_block(domain, file, path, column, dimension, checked, n)?.values),
        Element::I32 => Values::I32(read_column_block(domain, file, path, column, dimension, checked, n)?.values),
        Element::F64 => Values::F64(read_column_block(domain, file, path, column, dimension, checked, n)?.values),
    })
}

/// The columns of a table read from a file: this rank's id block of rows.
pub(crate) struct TableRead {
    table: &'static [Column],
    values: Vec<Option<Values>>,
    /// The rows (= ids) read.
    pub block: std::ops::Range<usize>,
    /// The file's row count.
    pub n_total: usize,
}

impl TableRead {
    /// The number of rows read (particles).
    pub fn rows(&self) -> usize {
        self.block.len()
    }

    /// The values of `column`, row-major, moved out (once per column).
    pub fn take<T: Value>(&mut self, column: &Column) -> Vec<T> {
        let k = self
            .table
            .iter()
            .position(|c| c == column)
            .unwrap_or_else(|| panic!("no column '{}' in the table", column.name));
        self.values[k]
            .take()
            .and_then(T::from_values)
            .unwrap_or_else(|| panic!("particles/{}: taken twice or not of its element type", column.name))
    }
}

/// Read every column of `table` from a file, whole, in table order
/// (`read_table_block` on one process).
pub(crate) fn read_table(
    file: &hdf5::File,
    path: &Path,
    table: &'static [Column],
    dimension: usize,
    checked: bool,
) -> Result<TableRead, String> {
    read_table_block(&Domain::serial(), file, path, table, dimension, checked)
}

/// Read this rank's id block (`id_block`) of every column of `table`, in
/// table order, each with one collective hyperslab read: the ids must be
/// 0..N in row order, every other column must have N rows. Every way a
/// file can be wrong is one message, the same on every rank.
pub(crate) fn read_table_block(
    domain: &Domain,
    file: &hdf5::File,
    path: &Path,
    table: &'static [Column],
    dimension: usize,
    checked: bool,
) -> Result<TableRead, String> {
    let here = path.display();
    assert_eq!(table.first(), Some(&ID), "the first column of a table is the id");
    let ids = read_column_block::<u64>(domain, file, path, &ID, dimension, checked, None)?;
    let (n, block) = (ids.n_total, ids.rows.clone());
    let in_order = ids.values.iter().zip(block.clone()).all(|(&id, k)| id == k as u64);
    domain.first_error(if in_order {
        Ok(())
    } else {
        Err(format!("{here}: the ids are not 0..{n} in row order"))
    })?;
    let mut values = vec![Some(Values::U64(ids.values))];
    for column in &table[1..] {
        values.push(Some(read_values(domain, file, path, column, dimension, checked, n)?));
    }
    Ok(TableRead {
        table,
        values,
        block,
        n_total: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_follow_the_widths() {
        let table = [ID, KIND, POSITION, VELOCITY, INTERNAL_ENERGY];
        assert_eq!(record_len(&table, 3), 1 + 1 + 3 + 3 + 1);
        assert_eq!(offset(&table, "id", 3), 0);
        assert_eq!(offset(&table, "position", 2), 2);
        assert_eq!(offset(&table, "velocity", 3), 5);
        assert_eq!(offset(&table, "internal_energy", 2), 6);
        assert_eq!(names(&table), ["id", "kind", "position", "velocity", "internal_energy"]);
        assert_eq!(Width::DD.get(3), 9);
    }

    #[test]
    fn records_carry_every_element_exactly() {
        assert_eq!(u64::from_record(f64::from_bits(u64::MAX - 3)), u64::MAX - 3);
        assert_eq!(u8::from_record(f64::from(Kind::Excluded.code())), 2);
        assert_eq!(i32::from_record(f64::from(-1i32)), -1);
        assert_eq!(i32::from_record(f64::from(i32::MIN)), i32::MIN);
    }

    #[test]
    fn unit_texts() {
        assert_eq!(KIND.unit.text(Some((1e-3, 1e-2))), "none; 0 fluid, 1 wall, 2 excluded");
        assert_eq!(POSITION.unit.text(None), "reduced length");
        assert_eq!(POSITION.unit.text(Some((2e-3, 1.0))), "reduced length; 1 = 2e-3 m");
        assert_eq!(VELOCITY.unit.text(Some((1.0, 4.0))), "reduced velocity; 1 = 2.5e-1 m/s");
        assert_eq!(
            INTERNAL_ENERGY.unit.text(Some((1.0, 2.0))),
            "reduced energy per mass; 1 = 2.5e-1 J/kg"
        );
        assert_eq!(ID.unit.text(Some((1.0, 2.0))), "none");
    }
}
