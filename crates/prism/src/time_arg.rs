//! The `--time SECONDS` and `--shutter OPEN,CLOSE` arguments of `prism render`.

/// Parses a frame time: a finite number of seconds (clap value parser).
pub fn parse_time(text: &str) -> Result<f32, String> {
    let t: f32 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    if t.is_finite() {
        Ok(t)
    } else {
        Err(format!("the frame time must be finite, got {text}"))
    }
}

/// Parses a shutter interval `OPEN,CLOSE`: two finite numbers of seconds, open ≤ close
/// (clap value parser).
pub fn parse_shutter(text: &str) -> Result<[f32; 2], String> {
    let parts: Vec<&str> = text.split(',').collect();
    let [open, close] = parts[..] else {
        return Err(format!(
            "expected OPEN,CLOSE (two numbers of seconds), got `{text}`"
        ));
    };
    let (open, close) = (parse_time(open)?, parse_time(close)?);
    if open > close {
        return Err(format!(
            "the shutter must open before it closes, got {open},{close}"
        ));
    }
    Ok([open, close])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shutter_and_time_values() {
        assert_eq!(parse_shutter("-0.25,0.5"), Ok([-0.25, 0.5]));
        assert_eq!(parse_shutter("0, 1"), Ok([0.0, 1.0]));
        assert!(parse_shutter("1,0").unwrap_err().contains("open before"));
        assert!(parse_shutter("1").unwrap_err().contains("OPEN,CLOSE"));
        assert!(parse_shutter("0,nan").unwrap_err().contains("finite"));
        assert_eq!(parse_time("2.5"), Ok(2.5));
        assert!(parse_time("inf").unwrap_err().contains("finite"));
        assert!(parse_time("soon").unwrap_err().contains("not a number"));
    }
}
