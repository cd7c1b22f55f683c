//! Tables of path points: the columns, the checks every table gets (with
//! errors that name where the bad value is: a CSV file's row and column, a
//! scenario key, a slice index), and the CSV reader.
//!
//! A table with a `t` column is timed (`t, x, y`); one without is
//! geometric (`x, y`, optionally `speed`, a per-point speed cap). Columns
//! may come in any order.

// Without `scenario` there is no CSV reader and no scenario keys: their
// locators and checks are unused.
#![cfg_attr(not(feature = "scenario"), allow(dead_code))]

use super::arc_length::NoCurve;
use super::path::Path;
use super::time_law::{SpeedLimits, Start};
use crate::error::{number, position, Error, Result};

/// A column of a path table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Column {
    /// Time (s): the table is timed.
    T,
    /// x (m).
    X,
    /// y (m).
    Y,
    /// Speed cap at the point (m/s), geometric tables only.
    Speed,
}

impl Column {
    /// Every column, in the canonical order.
    pub const ALL: [Column; 4] = [Column::T, Column::X, Column::Y, Column::Speed];

    /// The column's name in a CSV header and in `columns = [...]`.
    pub fn name(self) -> &'static str {
        match self {
            Column::T => "t",
            Column::X => "x",
            Column::Y => "y",
            Column::Speed => "speed",
        }
    }
}

/// Path points as rows of named columns.
#[derive(Clone, Debug, PartialEq)]
pub struct PathTable {
    /// The columns, in the order of the row values.
    pub columns: Vec<Column>,
    /// The rows.
    pub rows: Vec<Vec<f64>>,
}

/// Where a table came from, to name a bad value's place in errors.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Locator<'a> {
    /// Slices given to the Rust API: `x[3]`.
    Slices,
    /// `points` in a scenario: `reference.points[3][1]`.
    Inline,
    /// A CSV file: its name and the line of each row.
    Csv {
        /// The file's name as shown to the user.
        file: &'a str,
        /// Line number of each data row (1-based).
        lines: &'a [u64],
    },
}

impl Locator<'_> {
    /// The whole table.
    fn table(&self) -> String {
        match self {
            Locator::Slices => "path points".into(),
            Locator::Inline => "reference.points".into(),
            Locator::Csv { file, .. } => (*file).into(),
        }
    }

    /// Row `i` (0-based).
    fn row(&self, i: usize) -> String {
        match self {
            Locator::Slices => format!("point {i}"),
            Locator::Inline => format!("reference.points[{i}]"),
            Locator::Csv { file, lines } => format!("{file}, row {} (line {})", i + 1, lines[i]),
        }
    }

    /// Column `j` (0-based, named `c`) of row `i`.
    fn cell(&self, i: usize, j: usize, c: Column) -> String {
        match self {
            Locator::Slices => format!("{}[{i}]", c.name()),
            Locator::Inline => format!("reference.points[{i}][{j}]"),
            Locator::Csv { .. } => format!("{}, column {} ({})", self.row(i), j + 1, c.name()),
        }
    }

    /// The error of points no curve fits (`why`), `x` and `y` their
    /// coordinates: a file names its rows (counted as its other errors
    /// count them) and their values; slices and scenario keys keep the
    /// 0-based point indices of the Rust API.
    pub(crate) fn no_curve(&self, why: NoCurve, x: &[f64], y: &[f64]) -> Error {
        let at = |i: usize| format!("({}, {})", number(x[i]), number(y[i]));
        match (self, why) {
            (Locator::Csv { file, lines }, NoCurve::Cusp(i)) => Error::invalid(
                format!(
                    "{file}, rows {} and {} (lines {} and {})",
                    i + 1,
                    i + 2,
                    lines[i],
                    lines[i + 1]
                ),
                format!("{} and {}", at(i), at(i + 1)),
                "the spline through the points turns back on itself (a cusp) between these \
                 rows: space the points more evenly",
            ),
            (_, NoCurve::Cusp(i)) => Error::Inconsistent {
                fields: "path points".into(),
                reason: format!(
                    "the spline through them turns back on itself (a cusp) between points {i} \
                     and {}: space the points more evenly",
                    i + 1
                ),
            },
            (_, NoCurve::Overflow(total)) => Error::Inconsistent {
                fields: match self {
                    Locator::Csv { file, .. } => (*file).into(),
                    _ => "path points".into(),
                },
                reason: format!(
                    "the spline through them overflows: consecutive points too close for their \
                     turns, or coordinates too large (chord length {total:e} m)"
                ),
            },
        }
    }

    /// Column `j` of the header or the `columns` key.
    fn header(&self, j: usize) -> String {
        match self {
            Locator::Slices => format!("column {j}"),
            Locator::Inline => format!("reference.columns[{j}]"),
            Locator::Csv { file, .. } => format!("{file}, header, column {}", j + 1),
        }
    }
}

/// Checks a set of columns: known, each once, `x` and `y` present, `speed`
/// only without `t`.
pub(crate) fn check_columns(columns: &[Column], at: Locator) -> Result<()> {
    for (j, c) in columns.iter().enumerate() {
        if columns[..j].contains(c) {
            return Err(Error::invalid(at.header(j), c.name(), "appears twice"));
        }
    }
    for c in [Column::X, Column::Y] {
        if !columns.contains(&c) {
            return Err(Error::Parse(format!(
                "{}: no column `{}` (the columns are {}; a path needs `t, x, y` or `x, y` \
                 with an optional `speed`)",
                at.table(),
                c.name(),
                names(columns)
            )));
        }
    }
    if columns.contains(&Column::T) {
        if let Some(j) = columns.iter().position(|&c| c == Column::Speed) {
            return Err(Error::invalid(
                at.header(j),
                "speed",
                "speed caps are for untimed paths (a table with `t` is followed at its times)",
            ));
        }
    }
    Ok(())
}

/// `n` and the noun, plural unless `n` is 1.
fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

fn names(columns: &[Column]) -> String {
    if columns.is_empty() {
        return "none".into();
    }
    columns
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks the values of a table given column by column (equal lengths):
/// at least two points, every value finite, coordinates from a scenario or
/// a file within `MAX_POSITION`, times strictly increasing,
/// no point of an untimed path equal to the one before, speed caps positive.
/// `columns` gives the order in which the row's values are checked and
/// named.
pub(crate) fn check_values<'a>(
    columns: &[Column],
    get: &dyn Fn(Column) -> Option<&'a [f64]>,
    at: Locator,
) -> Result<()> {
    let x = get(Column::X).unwrap_or_default();
    let y = get(Column::Y).unwrap_or_default();
    let n = x.len();
    if n < 2 {
        return Err(Error::Parse(format!(
            "{}: {}: a path needs at least 2",
            at.table(),
            plural(n, "point")
        )));
    }
    let t = get(Column::T);
    for i in 0..n {
        for (j, &c) in columns.iter().enumerate() {
            let v = get(c).map_or(0.0, |col| col[i]);
            if !v.is_finite() {
                return Err(Error::invalid(
                    at.cell(i, j, c),
                    number(v),
                    "must be finite",
                ));
            }
            // Coordinates in scenarios within the bound of every scenario
            // position (the Rust API takes any finite ones, e.g. UTM).
            if matches!(c, Column::X | Column::Y) && !matches!(at, Locator::Slices) {
                position(&at.cell(i, j, c), v)?;
            }
            if c == Column::Speed && v <= 0.0 {
                return Err(Error::invalid(
                    at.cell(i, j, c),
                    number(v),
                    "a speed cap must be positive (a zero cap makes the path impossible)",
                ));
            }
            if c == Column::T && i > 0 && v <= t.map_or(0.0, |t| t[i - 1]) {
                return Err(Error::invalid(
                    at.cell(i, j, c),
                    number(v),
                    format!(
                        "times must be strictly increasing (the row before has t = {})",
                        t.map_or(0.0, |t| t[i - 1])
                    ),
                ));
            }
        }
        if t.is_none() && i > 0 && x[i] == x[i - 1] && y[i] == y[i - 1] {
            return Err(Error::invalid(
                at.row(i),
                format!("({}, {})", number(x[i]), number(y[i])),
                "repeats the point before it (an untimed path needs distinct consecutive points)",
            ));
        }
    }
    Ok(())
}

/// The byte offset of the first line at or after `byte` that is neither
/// blank nor a comment: where a record starts (the reader's positions
/// include the lines it skipped).
fn first_data_line(text: &str, mut byte: usize) -> usize {
    while byte < text.len() {
        let rest = &text[byte..];
        if !(rest.starts_with('#') || rest.starts_with('\n') || rest.starts_with("\r\n")) {
            break;
        }
        byte += rest.find('\n').map_or(rest.len(), |i| i + 1);
    }
    byte.min(text.len())
}

impl PathTable {
    /// The values of column `c`, if the table has it.
    pub fn column(&self, c: Column) -> Option<Vec<f64>> {
        let j = self.columns.iter().position(|&k| k == c)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }

    /// Whether the table is timed (has a `t` column).
    pub fn is_timed(&self) -> bool {
        self.columns.contains(&Column::T)
    }

    /// Checks the table: columns, row lengths and values.
    pub(crate) fn check(&self, at: Locator) -> Result<()> {
        check_columns(&self.columns, at)?;
        for (i, r) in self.rows.iter().enumerate() {
            if r.len() != self.columns.len() {
                return Err(Error::invalid(
                    at.row(i),
                    plural(r.len(), "value"),
                    format!(
                        "the columns {} need {} values per row",
                        names(&self.columns),
                        self.columns.len()
                    ),
                ));
            }
        }
        let cols: Vec<(Column, Vec<f64>)> = self
            .columns
            .iter()
            .filter_map(|&c| self.column(c).map(|v| (c, v)))
            .collect();
        let get = |c: Column| {
            cols.iter()
                .find(|(k, _)| *k == c)
                .map(|(_, v)| v.as_slice())
        };
        check_values(&self.columns, &get, at)
    }

    /// Reads a CSV table: a header row of column names (`t,x,y` or `x,y`
    /// with an optional `speed`, in any order), then one point per row;
    /// blank lines and lines starting with `#` are skipped, fields are
    /// trimmed. `file` names the file in errors, which give the row, the
    /// line and the column of a bad value. An untimed table whose points no
    /// spline fits (a cusp) is refused here, the error naming the two rows.
    #[cfg(feature = "scenario")]
    pub fn from_csv(text: &str, file: &str) -> Result<PathTable> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let parse_error = |e: csv::Error| Error::Parse(format!("{file}: {e}"));
        let header = reader.headers().map_err(parse_error)?.clone();
        if header.iter().all(str::is_empty) {
            return Err(Error::Parse(format!(
                "{file}: the file is empty (expected a header `t,x,y` or `x,y[,speed]` and at \
                 least 2 rows)"
            )));
        }
        let mut columns = Vec::with_capacity(header.len());
        for (j, name) in header.iter().enumerate() {
            let c = Column::ALL
                .into_iter()
                .find(|c| c.name() == name)
                .ok_or_else(|| {
                    Error::invalid(
                        format!("{file}, header, column {}", j + 1),
                        format!("{name:?}"),
                        "is not a path column (known: t, x, y, speed)",
                    )
                })?;
            columns.push(c);
        }
        let at_header = Locator::Csv { file, lines: &[] };
        check_columns(&columns, at_header)?;
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        let (mut line, mut counted) = (1, 0);
        for record in reader.records() {
            let record = record.map_err(parse_error)?;
            let start = record.position().map_or(0, |p| p.byte() as usize);
            let byte = first_data_line(text, start);
            line += text.as_bytes()[counted..byte]
                .iter()
                .filter(|&&b| b == b'\n')
                .count() as u64;
            counted = byte;
            lines.push(line);
            let at = Locator::Csv {
                file,
                lines: &lines,
            };
            let i = rows.len();
            if record.len() != columns.len() {
                return Err(Error::invalid(
                    at.row(i),
                    plural(record.len(), "value"),
                    format!(
                        "the header {} has {} columns",
                        names(&columns),
                        columns.len()
                    ),
                ));
            }
            let row = record
                .iter()
                .enumerate()
                .map(|(j, field)| {
                    field.parse::<f64>().map_err(|_| {
                        Error::invalid(
                            at.cell(i, j, columns[j]),
                            format!("{field:?}"),
                            "is not a number",
                        )
                    })
                })
                .collect::<Result<Vec<f64>>>()?;
            rows.push(row);
        }
        let table = PathTable { columns, rows };
        let at = Locator::Csv {
            file,
            lines: &lines,
        };
        table.check(at)?;
        // Points no spline fits (a cusp) are refused here, where the rows
        // are known; the path, built later, would say "points 1 and 2".
        if !table.is_timed() {
            let (x, y) = (table.column(Column::X), table.column(Column::Y));
            let (x, y) = (x.unwrap_or_default(), y.unwrap_or_default());
            super::arc_length::ArcLengthCurve::new(&super::path::points(&x, &y))
                .map_err(|why| at.no_curve(why, &x, &y))?;
        }
        Ok(table)
    }

    /// The path through the table's points: timed if it has a `t` column
    /// (then `limits` and `start` do not apply), else with the time law of
    /// `limits` from `start`.
    pub fn to_path(&self, limits: &SpeedLimits, start: Start) -> Result<Path> {
        let (x, y) = (self.column(Column::X), self.column(Column::Y));
        let (x, y) = (x.unwrap_or_default(), y.unwrap_or_default());
        match self.column(Column::T) {
            Some(t) => Path::timed(&t, &x, &y),
            None => {
                Path::untimed_from(&x, &y, self.column(Column::Speed).as_deref(), limits, start)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_columns_in_any_order_with_comments() {
        let t = PathTable::from_csv("# a path\ny, x,speed\n0,0,1\n\n1, 2 ,0.5\n", "p.csv").unwrap();
        assert_eq!(t.columns, vec![Column::Y, Column::X, Column::Speed]);
        assert_eq!(t.rows, vec![vec![0.0, 0.0, 1.0], vec![1.0, 2.0, 0.5]]);
        assert_eq!(t.column(Column::X), Some(vec![0.0, 2.0]));
        assert!(!t.is_timed());
    }

    fn err(text: &str) -> String {
        PathTable::from_csv(text, "p.csv").unwrap_err().to_string()
    }

    #[test]
    fn errors_name_file_row_line_and_column() {
        assert!(err("").contains("p.csv: the file is empty"));
        assert!(err("x,y,z\n").contains("p.csv, header, column 3 = \"z\""));
        assert!(err("x,x\n").contains("p.csv, header, column 2 = x: appears twice"));
        assert!(err("t,x\n").contains("no column `y`"));
        assert!(err("t,x,y,speed\n").contains("column 4 = speed"));
        assert!(err("x,y\n1,2\n").contains("p.csv: 1 point: a path needs at least 2"));
        assert!(err("x,y\n1,2\n3\n").contains("p.csv, row 2 (line 3) = 1 value:"));
        let e = err("# a\nx,y\n1,2\n# c\n\n3,NaN\n");
        assert!(
            e.contains("p.csv, row 2 (line 6), column 2 (y) = NaN: must be finite"),
            "{e}"
        );
        let e = err("# a\nx,y\n1,-inf\n3,3\n");
        assert!(
            e.contains("p.csv, row 1 (line 3), column 2 (y) = -inf"),
            "{e}"
        );
        assert!(err("x,y\n1,2\n3,inf\n").contains("column 2 (y) = inf"));
        assert!(err("x,y\n1,2\n3,abc\n").contains("column 2 (y) = \"abc\": is not a number"));
        let e = err("t,x,y\n0,0,0\n1,1,0\n1,2,0\n");
        assert!(
            e.contains(
                "p.csv, row 3 (line 4), column 1 (t) = 1: times must be strictly increasing"
            ),
            "{e}"
        );
        let e = err("# a cusp\nx,y\n0,0\n1,0\n\n0,0\n");
        assert!(
            e.contains(
                "p.csv, rows 2 and 3 (lines 4 and 6) = (1, 0) and (0, 0): the spline through the \
                 points turns back on itself (a cusp)"
            ),
            "{e}"
        );
        let e = err("x,y\n0,0\n1,1\n1,1\n");
        assert!(
            e.contains("p.csv, row 3 (line 4) = (1, 1): repeats the point before it"),
            "{e}"
        );
        assert!(err("x,y,speed\n0,0,1\n1,1,0\n")
            .contains("column 3 (speed) = 0: a speed cap must be positive"));
    }

    /// The checks of a table in a scenario name the key.
    #[test]
    fn inline_tables_name_the_key() {
        let table = PathTable {
            columns: vec![Column::T, Column::X, Column::Y],
            rows: vec![vec![0.0, 0.0, 0.0], vec![1.0, 1.0]],
        };
        let e = table.check(Locator::Inline).unwrap_err().to_string();
        assert!(e.contains("reference.points[1] = 2 values"), "{e}");
        let table = PathTable {
            columns: vec![Column::X, Column::Y],
            rows: vec![vec![0.0, 0.0], vec![1.0, f64::NAN]],
        };
        let e = table.check(Locator::Inline).unwrap_err().to_string();
        assert!(e.contains("reference.points[1][1] = NaN"), "{e}");
    }
}
