//! Evaluates NURBS curves and surfaces given as JSON on stdin and prints derivatives as JSON (used by the geomdl
//! interop test).
//!
//! Input: `{"cases": [case, ...]}` where a case is either
//! `{"kind": "curve", "degree", "knots", "control_points": [[x,y,z],...], "weights": [..] | null, "params": [u,...],
//! "order"}` or `{"kind": "surface", "degree_u", "degree_v", "knots_u", "knots_v", "count_u", "count_v",
//! "control_points" (u-major), "weights", "params": [[u,v],...], "order"}`.
//! Output: `{"results": [r, ...]}`: for a curve `r[i][k]` is the k-th derivative at `params[i]`; for a surface
//! `r[i][k][l]` is `d^(k+l)S/du^k dv^l` for `k + l <= order`. A case that fails gives `{"error": "..."}`.

use glam::DVec3;
use montedoro_nurbs::{NurbsCurve, NurbsSurface};
use serde_json::{Value, json};
use std::io::Read;

fn num(v: &Value, key: &str) -> Result<usize, String> {
    v.get(key)
        .and_then(Value::as_u64)
        .map(|x| x as usize)
        .ok_or(format!("missing integer '{key}'"))
}

fn floats(v: &Value) -> Result<Vec<f64>, String> {
    v.as_array()
        .ok_or("expected an array")?
        .iter()
        .map(|x| x.as_f64().ok_or_else(|| "expected a number".to_string()))
        .collect()
}

fn field_floats(v: &Value, key: &str) -> Result<Vec<f64>, String> {
    floats(v.get(key).ok_or(format!("missing '{key}'"))?)
}

fn points(v: &Value) -> Result<Vec<DVec3>, String> {
    v.get("control_points")
        .and_then(Value::as_array)
        .ok_or("missing 'control_points'")?
        .iter()
        .map(|p| {
            let f = floats(p)?;
            match f.as_slice() {
                [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
                _ => Err("a control point needs 3 coordinates".to_string()),
            }
        })
        .collect()
}

fn weights(v: &Value) -> Result<Option<Vec<f64>>, String> {
    match v.get("weights") {
        None | Some(Value::Null) => Ok(None),
        Some(w) => floats(w).map(Some),
    }
}

fn vec3(p: DVec3) -> Value {
    json!([p.x, p.y, p.z])
}

fn eval_case(case: &Value) -> Result<Value, String> {
    let order = num(case, "order")?;
    match case.get("kind").and_then(Value::as_str) {
        Some("curve") => {
            let c = NurbsCurve::new(
                num(case, "degree")?,
                field_floats(case, "knots")?,
                points(case)?,
                weights(case)?,
            )
            .map_err(|e| e.to_string())?;
            let params = field_floats(case, "params")?;
            Ok(Value::Array(
                params
                    .iter()
                    .map(|&u| Value::Array(c.derivatives(u, order).into_iter().map(vec3).collect()))
                    .collect(),
            ))
        }
        Some("surface") => {
            let s = NurbsSurface::new(
                num(case, "degree_u")?,
                num(case, "degree_v")?,
                field_floats(case, "knots_u")?,
                field_floats(case, "knots_v")?,
                points(case)?,
                num(case, "count_u")?,
                num(case, "count_v")?,
                weights(case)?,
            )
            .map_err(|e| e.to_string())?;
            let params = case
                .get("params")
                .and_then(Value::as_array)
                .ok_or("missing 'params'")?;
            let mut out = Vec::with_capacity(params.len());
            for uv in params {
                let f = floats(uv)?;
                let [u, v] = f.as_slice() else {
                    return Err("a surface parameter needs 2 values".into());
                };
                let d = s.derivatives(*u, *v, order);
                let rows: Vec<Value> = (0..=order)
                    .map(|k| Value::Array((0..=order - k).map(|l| vec3(d[k][l])).collect()))
                    .collect();
                out.push(Value::Array(rows));
            }
            Ok(Value::Array(out))
        }
        _ => Err("'kind' must be \"curve\" or \"surface\"".into()),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut input = String::new();
    std::io::stdin().read_to_string(&mut input)?;
    let doc: Value = serde_json::from_str(&input)?;
    let cases = doc
        .get("cases")
        .and_then(Value::as_array)
        .ok_or("input needs a 'cases' array")?;
    let results: Vec<Value> = cases
        .iter()
        .map(|c| eval_case(c).unwrap_or_else(|e| json!({ "error": e })))
        .collect();
    println!("{}", json!({ "results": results }));
    Ok(())
}
