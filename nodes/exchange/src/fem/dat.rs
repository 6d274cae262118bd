//! Readers for the CalculiX `.dat` print tables: nodal displacements and total reaction forces.

use super::FemError;
use std::io::BufRead;
use std::path::Path;

/// Parses a Fortran real, including the exponent form without `E` (`1.234567-100`) that three-digit exponents
/// take in fixed-width output. Rejects NaN and infinities.
fn parse_real(s: &str) -> Option<f64> {
    let v = s.parse::<f64>().ok().or_else(|| {
        let cut = s.rfind(['+', '-']).filter(|&i| i > 0)?;
        let (m, e) = s.split_at(cut);
        format!("{m}E{e}").parse::<f64>().ok()
    })?;
    v.is_finite().then_some(v)
}

fn lines(path: &Path) -> Result<impl Iterator<Item = (usize, std::io::Result<String>)>, FemError> {
    let file = std::fs::File::open(path).map_err(|source| FemError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(std::io::BufReader::new(file)
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l)))
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> FemError + '_ {
    move |source| FemError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn parse_err(path: &Path, line: usize, message: String) -> FemError {
    FemError::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// The set name in a table header `… for set NAME and time …`.
fn set_name(header: &str) -> String {
    header
        .split_once(" for set ")
        .map(|(_, rest)| rest.split_whitespace().next().unwrap_or("").to_string())
        .unwrap_or_default()
}

/// Reads every `displacements (vx,vy,vz)` table of a CalculiX `.dat` file, in file order: `(node, [ux, uy, uz])`
/// in metres. A single static step prints one table per `*NODE PRINT` set; several steps or increments repeat
/// the tables. A non-numeric or non-finite value in a table row is an error naming the line.
pub fn read_dat_displacements(path: &Path) -> Result<Vec<(u32, [f64; 3])>, FemError> {
    let mut out = Vec::new();
    let mut in_table = false;
    for (no, line) in lines(path)? {
        let line = line.map_err(io_err(path))?;
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if t.starts_with("displacements (vx,vy,vz)") {
            in_table = true;
            continue;
        }
        if !in_table {
            continue;
        }
        let mut it = t.split_whitespace();
        let Some(node) = it.next().and_then(|s| s.parse::<u32>().ok()) else {
            // Another table's header ends this one.
            in_table = false;
            continue;
        };
        let mut u = [0.0; 3];
        for c in &mut u {
            *c = it
                .next()
                .and_then(parse_real)
                .ok_or_else(|| parse_err(path, no, format!("bad displacement row `{t}`")))?;
        }
        if it.next().is_some() {
            return Err(parse_err(
                path,
                no,
                format!("displacement row `{t}` has extra values"),
            ));
        }
        out.push((node, u));
    }
    Ok(out)
}

/// Reads every `total force (fx,fy,fz)` line of a CalculiX `.dat` file (`*NODE PRINT … TOTALS=YES` of RF):
/// `(set name, [Fx, Fy, Fz])` in newtons, in file order.
pub fn read_dat_totals(path: &Path) -> Result<Vec<(String, [f64; 3])>, FemError> {
    let mut out = Vec::new();
    let mut pending: Option<(String, usize)> = None;
    for (no, line) in lines(path)? {
        let line = line.map_err(io_err(path))?;
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if t.starts_with("total force (fx,fy,fz)") {
            pending = Some((set_name(t), no));
            continue;
        }
        if let Some((set, _)) = pending.take() {
            let vals: Vec<f64> = t.split_whitespace().filter_map(parse_real).collect();
            if vals.len() != 3 || t.split_whitespace().count() != 3 {
                return Err(parse_err(path, no, format!("bad total force row `{t}`")));
            }
            out.push((set, [vals[0], vals[1], vals[2]]));
        }
    }
    if let Some((_, no)) = pending {
        return Err(parse_err(
            path,
            no,
            "total force header without values".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_reals() {
        assert_eq!(parse_real("-2.153140E-02"), Some(-2.153140e-2));
        assert_eq!(parse_real("1.234567-100"), Some(1.234567e-100));
        assert_eq!(parse_real("1.5+100"), Some(1.5e100));
        assert_eq!(parse_real("NaN"), None);
        assert_eq!(parse_real("abc"), None);
        assert_eq!(parse_real("-"), None);
    }
}
