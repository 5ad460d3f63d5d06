//! The tables people keep in spreadsheets (measurements for `compare`, results for `anova`), read
//! with the `csv` crate so that quoting is RFC 4180's: a quoted cell may hold the delimiter, a
//! doubled quote or a line break. What spreadsheets add on top is handled here once for every
//! reader: a UTF-8 byte-order mark, cells padded with spaces (also around their quotes), and
//! empty rows (blank lines, or a row of bare delimiters that a sheet exports for a cleared row).
//! Each row keeps the 1-based line it starts on, for errors that name it.

/// One data row: the line it starts on (1-based) and its cells, trimmed and unquoted.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// 1-based line of the file where the row starts.
    pub line: usize,
    /// The cells, in file order.
    pub cells: Vec<String>,
}

/// A table: its header row and its data rows, empty rows left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// 1-based line of the header.
    pub header_line: usize,
    /// The header's cells.
    pub header: Vec<String>,
    /// The data rows after the header.
    pub rows: Vec<Row>,
}

/// Reads `text` as a table separated by `delimiter` (a byte: `b','` or `b'\t'`). `Ok(None)` when
/// it holds no row at all.
///
/// # Errors
///
/// A sentence naming the line where the `csv` crate stopped (it does not stop on text that is
/// valid UTF-8, which a `&str` is; kept so that no input can panic).
pub fn read(text: &str, delimiter: u8) -> Result<Option<Table>, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .has_headers(false)
        // Rows of the wrong length are the callers' to report, with their own numbers.
        .flexible(true)
        .from_reader(text.as_bytes());
    let bytes = text.as_bytes();
    let (mut line, mut counted) = (1, 0);
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| match e.position() {
            Some(p) => format!("line {}: {e}", p.line()),
            None => e.to_string(),
        })?;
        let cells: Vec<String> = record.iter().map(|c| unquote(c).to_string()).collect();
        if cells.iter().all(String::is_empty) {
            continue;
        }
        // `csv` places a record after blank lines at the end of the record before them (its
        // line and byte): count the lines up to the record's first character instead.
        let mut start = record
            .position()
            .map_or(0, |p| usize::try_from(p.byte()).unwrap_or(usize::MAX))
            .min(bytes.len());
        while matches!(bytes.get(start), Some(b'\n' | b'\r')) {
            start += 1;
        }
        line += bytes[counted..start]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        counted = start;
        rows.push(Row { line, cells });
    }
    let mut rows = rows.into_iter();
    Ok(rows.next().map(|h| Table {
        header_line: h.line,
        header: h.cells,
        rows: rows.collect(),
    }))
}

/// The delimiter of a table whose first row is `text`'s first non-empty line: a tab when that
/// line has tabs and no comma (a sheet's tab-separated export), else a comma.
pub fn delimiter_of(text: &str) -> u8 {
    let first = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .unwrap_or_default();
    if !first.contains(',') && first.contains('\t') {
        b'\t'
    } else {
        b','
    }
}

/// Trims a cell and removes one pair of surrounding double quotes left by padding: `csv`
/// unquotes `"a"` but keeps ` "a"` (a quote after a space is text).
fn unquote(cell: &str) -> &str {
    let cell = cell.trim();
    cell.strip_prefix('"')
        .and_then(|inner| inner.strip_suffix('"'))
        .map_or(cell, str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(t: &Table) -> Vec<(usize, Vec<&str>)> {
        t.rows
            .iter()
            .map(|r| (r.line, r.cells.iter().map(String::as_str).collect()))
            .collect()
    }

    #[test]
    fn quoted_cells_hold_commas_quotes_and_line_breaks() {
        let t = read(
            "a,b\n\"x, y\",\"say \"\"hi\"\"\"\n\"two\nlines\",3\n4,5\n",
            b',',
        )
        .unwrap()
        .unwrap();
        assert_eq!(t.header, ["a", "b"]);
        // The third record starts on line 3 and ends on line 4, so the last one is on line 5.
        assert_eq!(
            cells(&t),
            [
                (2, vec!["x, y", "say \"hi\""]),
                (3, vec!["two\nlines", "3"]),
                (5, vec!["4", "5"])
            ]
        );
    }

    #[test]
    fn a_spreadsheets_padding_marks_and_empty_rows_are_left_out() {
        let t = read(
            "\u{feff}\n rig , \"variety\"\n\n  \n,,\n free-fall , \"Jinong 1\" \n,x\n",
            b',',
        )
        .unwrap()
        .unwrap();
        assert_eq!(
            (t.header_line, t.header.clone()),
            (2, vec!["rig".into(), "variety".into()])
        );
        // Blank, space-only and bare-comma rows are skipped; the rest keep their lines, and a
        // row that is only partly empty (line 7) is the caller's to judge.
        assert_eq!(
            cells(&t),
            [(6, vec!["free-fall", "Jinong 1"]), (7, vec!["", "x"])]
        );
    }

    #[test]
    fn a_windows_sheets_line_ends_keep_the_line_numbers() {
        let t = read("a,b\r\n\r\n1,2\r\n\"x\r\ny\",3\r\n4,5\r\n", b',')
            .unwrap()
            .unwrap();
        assert_eq!(
            cells(&t),
            [
                (3, vec!["1", "2"]),
                (4, vec!["x\r\ny", "3"]),
                (6, vec!["4", "5"])
            ]
        );
    }

    #[test]
    fn rows_of_any_length_reach_the_caller_and_nothing_is_no_table() {
        let t = read("a\tb\n1\n1\t2\t3\n", b'\t').unwrap().unwrap();
        assert_eq!(cells(&t), [(2, vec!["1"]), (3, vec!["1", "2", "3"])]);
        assert_eq!(read("", b',').unwrap(), None);
        assert_eq!(read("\u{feff}\n \n,\n", b',').unwrap(), None);
    }

    #[test]
    fn the_delimiter_is_a_tab_only_for_a_tab_separated_header() {
        assert_eq!(delimiter_of("\n\na\tb\n1,2"), b'\t');
        assert_eq!(delimiter_of("a,b\tc\n"), b',');
        assert_eq!(delimiter_of("a;b\n"), b',');
        assert_eq!(delimiter_of(""), b',');
    }
}
