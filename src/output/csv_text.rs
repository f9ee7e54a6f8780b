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

/// `n * x * 10^shift` computed in decimal on the shortest digits that give
/// back `x` (what ryu writes for it), then rounded once to a float: the
/// times `step * dt` and bin edges `i * w` of the files. Multiplying the
/// floats instead rounds `x` first, so `3 * 2.5e-5` comes out as
/// `0.00007500000000000001` and an edge `42 * 1e-7` m as `4.199999999999999` um, and exact
/// joins on the written values fail; this writes `0.000075` and `4.2`.
pub fn decimal_multiple(n: u64, x: f64, shift: i32) -> f64 {
    let float = || n as f64 * x * 10f64.powi(shift);
    if !x.is_finite() || x == 0.0 {
        return float();
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(x.abs());
    let (mantissa, exp) = text.split_once('e').unwrap_or((text, "0"));
    let (whole, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{whole}{frac}");
    let (Ok(m), Ok(e)) = (digits.parse::<u128>(), exp.parse::<i32>()) else {
        return float();
    };
    let Some(product) = m.checked_mul(n as u128) else {
        return float();
    };
    let sign = if x < 0.0 { "-" } else { "" };
    let e = e - frac.len() as i32 + shift;
    format!("{sign}{product}e{e}")
        .parse()
        .unwrap_or_else(|_| float())
}

#[cfg(test)]
mod tests {
    use super::decimal_multiple;

    #[test]
    fn multiples_are_the_decimal_products() {
        let shortest = |v: f64| ryu::Buffer::new().format(v).to_string();
        // Float products that carry noise; the decimal ones do not.
        assert_eq!(shortest(3.0 * 2.5e-5), "0.00007500000000000001");
        assert_eq!(shortest(decimal_multiple(3, 2.5e-5, 0)), "0.000075");
        assert_eq!(shortest(42.0 * 1e-7 * 1e6), "4.199999999999999");
        assert_eq!(shortest(decimal_multiple(42, 1e-7, 6)), "4.2");
        assert_eq!(shortest(decimal_multiple(62, 1e-7, 6)), "6.2");
        assert_eq!(shortest(decimal_multiple(7, -0.3, 0)), "-2.1");
        assert_eq!(decimal_multiple(0, 2.5e-5, 0), 0.0);
        assert_eq!(decimal_multiple(u64::MAX, 1.5, 0), u64::MAX as f64 * 1.5);
        // Every multiple of a step is the float nearest its decimal value.
        for k in 0..2000u64 {
            let v = decimal_multiple(k, 1e-5, 0);
            assert_eq!(v, format!("{k}e-5").parse::<f64>().unwrap(), "k = {k}");
        }
    }
}
