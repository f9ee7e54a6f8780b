//! The text of CSV rows that hold only numbers, empty fields and plain
//! words, formatted without serde: the bytes `csv::Writer::serialize` writes
//! for the same row (ryu for floats, itoa for integers, an empty field for
//! `None`, `\n` after each record), at a fraction of its cost. The files with
//! a row per particle or per collision use it: at N = 1e7 `particles.csv`
//! alone is ten million rows.

/// A row that writes its own CSV text.
pub trait TextRow {
    /// The header line, without its terminator: the field names in order.
    const HEADER: &'static str;
    /// Appends the row's fields and its terminator to `out`.
    fn write(&self, out: &mut Vec<u8>);
}

/// The fields of one record, appended to a buffer with a comma between.
pub struct Record<'a> {
    out: &'a mut Vec<u8>,
    first: bool,
}

impl<'a> Record<'a> {
    pub fn new(out: &'a mut Vec<u8>) -> Self {
        Record { out, first: true }
    }

    fn separate(&mut self) {
        if !self.first {
            self.out.push(b',');
        }
        self.first = false;
    }

    /// A float as ryu writes it (`NaN`, `inf`, `-inf` when not finite).
    pub fn float(&mut self, v: f64) -> &mut Self {
        self.separate();
        self.out
            .extend_from_slice(ryu::Buffer::new().format(v).as_bytes());
        self
    }

    pub fn int(&mut self, v: impl itoa::Integer) -> &mut Self {
        self.separate();
        self.out
            .extend_from_slice(itoa::Buffer::new().format(v).as_bytes());
        self
    }

    /// A name made of ASCII letters, digits and underscores: never quoted.
    pub fn word(&mut self, w: &str) -> &mut Self {
        debug_assert!(!w.is_empty() && w.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'));
        self.separate();
        self.out.extend_from_slice(w.as_bytes());
        self
    }

    pub fn opt_float(&mut self, v: Option<f64>) -> &mut Self {
        match v {
            Some(v) => self.float(v),
            None => self.empty(),
        }
    }

    pub fn opt_int(&mut self, v: Option<impl itoa::Integer>) -> &mut Self {
        match v {
            Some(v) => self.int(v),
            None => self.empty(),
        }
    }

    fn empty(&mut self) -> &mut Self {
        self.separate();
        self
    }

    /// Ends the record.
    pub fn end(&mut self) {
        self.out.push(b'\n');
    }
}
