//! A minimal writer of NumPy `.npy` files (format version 1.0): little-endian float64, C order,
//! so `numpy.load` reads the array back with the given shape.

use std::io::{self, Write};

/// Writes the header for a float64 array of `shape`, then the values produced by `fill`, which
/// must write exactly `shape.iter().product()` values in C order.
///
/// # Errors
/// Any I/O error of `out`, or `InvalidData` if `fill` wrote the wrong number of values.
pub fn write_f64<W: Write>(
    out: &mut W,
    shape: &[usize],
    fill: impl FnOnce(&mut dyn FnMut(f64)),
) -> io::Result<()> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_text = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_text}, }}");
    // Magic (6) + version (2) + header length (2) + header, padded with spaces and a newline to
    // a multiple of 64 bytes.
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    out.write_all(b"\x93NUMPY\x01\x00")?;
    let len = u16::try_from(header.len()).map_err(|_| io::Error::other("npy header too long"))?;
    out.write_all(&len.to_le_bytes())?;
    out.write_all(header.as_bytes())?;
    let expected: usize = shape.iter().product();
    let mut count = 0usize;
    let mut err = None;
    fill(&mut |v| {
        count += 1;
        if err.is_none()
            && let Err(e) = out.write_all(&v.to_le_bytes())
        {
            err = Some(e);
        }
    });
    if let Some(e) = err {
        return Err(e);
    }
    if count != expected {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("npy: wrote {count} values for shape {shape:?} ({expected} expected)"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_aligned_and_data_follows() {
        let mut buf = Vec::new();
        super::write_f64(&mut buf, &[2, 3], |f| (0..6).for_each(|i| f(i as f64))).unwrap();
        assert_eq!(&buf[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([buf[8], buf[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        let header = std::str::from_utf8(&buf[10..10 + hl]).unwrap();
        assert!(header.contains("'shape': (2, 3)") && header.ends_with('\n'));
        assert_eq!(buf.len(), 10 + hl + 48);
        assert_eq!(
            f64::from_le_bytes(buf[10 + hl + 40..].try_into().unwrap()),
            5.0
        );
        let mut short = Vec::new();
        assert!(super::write_f64(&mut short, &[4], |f| f(1.0)).is_err());
    }
}
