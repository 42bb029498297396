//! `auvms allocate`: wrench demands on stdin, six numbers a line, to the thrusts a vehicle's
//! allocator gives them, the wrench those attain and whether the demand saturated. The
//! allocator keeps its warm start from line to line, as from tick to tick.

use std::io::{BufRead, Write};

use auvms_actuation::{Actuation, Allocation, Wrench};

use crate::commands::BadInput;

#[derive(Debug, clap::Args)]
pub struct AllocateArgs {
    /// A built-in vehicle (paper_8_vectored, bluerov2_heavy_t200) or a vehicle actuation file.
    #[arg(long)]
    pub vehicle: String,
    /// One JSON object a line: {"line", "thrusts_n", "attained", "saturated", "scale"}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &AllocateArgs) -> anyhow::Result<()> {
    let vehicle = Actuation::load(&args.vehicle)?;
    let mut allocator = vehicle.allocator();
    let count = allocator.count();
    let mut out = std::io::stdout().lock();
    for (index, line) in std::io::stdin().lock().lines().enumerate() {
        let number = index + 1;
        let line = line?;
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let demand = parse_demand(text)
            .map_err(|problem| BadInput(format!("stdin line {number}: {problem}")))?;
        let allocation = allocator.solve(&demand);
        let printed = if args.json {
            json_line(number, &allocation, count)
        } else {
            text_line(&allocation, count)
        };
        match writeln!(out, "{printed}") {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
            other => other?,
        }
    }
    Ok(())
}

/// Six finite numbers separated by spaces, tabs or commas.
fn parse_demand(text: &str) -> Result<Wrench, String> {
    let fields: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|f| !f.is_empty())
        .collect();
    if fields.len() != 6 {
        return Err(format!(
            "{} numbers, expected 6 (X Y Z in N, K M N in N m)",
            fields.len()
        ));
    }
    let mut demand = [0.0; 6];
    for (i, field) in fields.iter().enumerate() {
        demand[i] = match field.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => return Err(format!("field {} {field:?} is not a finite number", i + 1)),
        };
    }
    Ok(demand)
}

fn joined(values: &[f64]) -> String {
    values
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(" ")
}

fn text_line(allocation: &Allocation, count: usize) -> String {
    format!(
        "thrusts_n {} attained {} saturated {}",
        joined(&allocation.thrusts_n[..count]),
        joined(&allocation.attained),
        allocation.saturated
    )
}

fn json_line(number: usize, allocation: &Allocation, count: usize) -> String {
    serde_json::json!({
        "line": number,
        "thrusts_n": &allocation.thrusts_n[..count],
        "attained": allocation.attained,
        "saturated": allocation.saturated,
        "scale": allocation.scale,
    })
    .to_string()
}
