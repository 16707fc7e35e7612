//! The plan as a readable table (the default output of `perimeter plan`): the paper's
//! Table I with the stretch, margin, gain, detection distance, initial position,
//! detection check and tolerable latency of each defender, then what is uncovered, where one
//! intruder more is still guaranteed (a partial layer's stretches), what is unused, how the
//! placement was searched, and a one-line verdict that ends with the plan's largest tolerable
//! latency.

use std::fmt::Write;

use super::json::{
    AssignmentReport, CoveredReport, FleetReport, PlanReport, PlannedBudget, SearchReport, StretchReport,
};
use super::{fmt_ms as ms, fmt_num, Plan};

/// Renders `plan`; `name` is the scenario's name, if it has one.
pub fn render(plan: &Plan, name: Option<&str>) -> String {
    let report = PlanReport::from(plan);
    let mut out = String::new();
    let intruder = &report.intruder;
    let at = intruder
        .position
        .map_or("unknown initial position".to_string(), |p| format!("starts at {}", point(p)));
    let title = name.map_or(String::new(), |n| format!("{n}: "));
    let _ = writeln!(
        out,
        "{title}intruder v_A = {}, eps = {}, {at}",
        fmt_num(intruder.max_speed),
        intruder.epsilon
    );
    let _ = writeln!(out, "control: {}", control_line(report.control.as_ref()));
    out.push('\n');
    let layered = report.layers > 1 || report.partial_layer;
    if layered {
        let partial = if report.partial_layer {
            format!(", and the partial layer {} of the defenders they do not need", report.layers)
        } else {
            String::new()
        };
        let _ = writeln!(out, "layers: {} (one complete cover per intruder at once){partial}", report.layers);
    }
    let limited = report.assignments.iter().any(|a| a.max_accel.is_some());
    out.push_str(&assignments_table(&report.assignments, report.control.is_some(), layered, limited));
    out.push('\n');
    out.push_str(&uncovered_lines(&report.uncovered, report.layers > 1));
    if let Some(fleet) = report.fleet.as_ref().filter(|_| limited) {
        let _ = writeln!(out, "dynamics: {}", fleet_line(fleet));
    }
    if report.partial_layer {
        out.push_str(&beyond_lines(&report.beyond, report.layers));
    }
    let unused = if report.unused.is_empty() { "none".to_string() } else { report.unused.join(", ") };
    let _ = writeln!(out, "unused: {unused}");
    if let Some(search) = &report.search {
        let _ = writeln!(out, "placement: {}", search_line(search));
    }
    let _ = writeln!(out, "verdict: {}", verdict(&report));
    out
}

fn point([x, y]: [f64; 2]) -> String {
    format!("({}, {})", fmt_num(x), fmt_num(y))
}

fn percent(x: f64) -> String {
    format!("{:.2}%", 100.0 * x)
}

fn control_line(control: Option<&PlannedBudget>) -> String {
    match control {
        Some(c) => format!(
            "period {}, latency budget {}: the robust law of docs/robust-control.md, capacities l*(v_D, s, latency + period)",
            ms(c.period),
            ms(c.latency_budget)
        ),
        None => "none: the paper's continuous-time law; tau_max is for a period -> 0 (the latency + period a stretch tolerates)".to_string(),
    }
}

fn assignments_table(rows: &[AssignmentReport], robust: bool, layered: bool, limited: bool) -> String {
    let mut header = vec!["defender", "v_D", "s", "l*"];
    if limited {
        header.extend(["a", "v_c", "l*_a", "any law"]);
    } else if robust {
        header.push("l* robust");
    }
    if layered {
        header.push("layer");
    }
    header.extend([
        "side", "from", "to", "length", "margin", "gamma", "d_LR", "position", "h_L, h_R", "safe", "tau_max",
    ]);
    let capacity = |c: Option<f64>| c.map_or("none".to_string(), fmt_num);
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|a| {
            let mut row = vec![
                format!("{}{}", a.defender, if a.explicit { "" } else { "*" }),
                fmt_num(a.max_speed),
                fmt_num(a.guard),
                capacity(a.capacity),
            ];
            if limited {
                let limit = |x: Option<f64>| x.map_or("-".to_string(), fmt_num);
                row.extend([
                    limit(a.max_accel),
                    limit(a.cruise_speed),
                    if a.max_accel.is_some() { capacity(a.robust_capacity) } else { "-".to_string() },
                    limit(a.any_law_limit),
                ]);
            } else if robust {
                row.push(capacity(a.robust_capacity));
            }
            if layered {
                row.push(a.layer.to_string());
            }
            row.extend([
                a.side.to_string(),
                point(a.from),
                point(a.to),
                fmt_num(a.length),
                percent(a.margin),
                format!("{:.2}", a.gamma),
                fmt_num(a.detection_distance),
                point(a.position),
                a.barriers.map_or("-".to_string(), |[l, r]| format!("{}, {}", fmt_num(l), fmt_num(r))),
                if a.initially_safe { "yes" } else { "NO" }.to_string(),
                ms(a.max_latency),
            ]);
            row
        })
        .collect();
    let mut widths: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for row in &cells {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |row: &[String]| {
        let padded: Vec<String> = row.iter().zip(&widths).map(|(c, &w)| format!("{c:<w$}")).collect();
        padded.join("  ").trim_end().to_string() + "\n"
    };
    let mut out = line(&header.iter().map(|h| h.to_string()).collect::<Vec<_>>());
    if cells.is_empty() {
        out.push_str("(no defender assigned)\n");
    }
    for row in &cells {
        out.push_str(&line(row));
    }
    if rows.iter().any(|a| !a.explicit) {
        out.push_str("* placed by the planner\n");
    }
    out
}

fn uncovered_lines(stretches: &[StretchReport], layered: bool) -> String {
    if stretches.is_empty() {
        return "uncovered: none\n".to_string();
    }
    let mut out = format!("uncovered: {} stretch(es)\n", stretches.len());
    for s in stretches {
        let need = fmt_num(s.shortfall);
        let layer = if layered { format!("layer {}, ", s.layer) } else { String::new() };
        let _ = writeln!(
            out,
            "  {layer}side {} from {} to {}, length {}: needs {need} more capacity: one more defender with l* > {need} and 2s <= {need}",
            s.side,
            point(s.from),
            point(s.to),
            fmt_num(s.length)
        );
    }
    out
}

/// Where the partial layer guarantees intruder `layers + 1`.
fn beyond_lines(stretches: &[CoveredReport], layers: usize) -> String {
    let total: f64 = stretches.iter().map(|s| s.length).sum();
    let mut out = format!(
        "beyond {layers} intruder(s): one more is guaranteed on {} stretch(es), {} in all (the partial layer's)\n",
        stretches.len(),
        fmt_num(total)
    );
    for s in stretches {
        let _ = writeln!(
            out,
            "  side {} from {} to {}, length {}",
            s.side,
            point(s.from),
            point(s.to),
            fmt_num(s.length)
        );
    }
    out
}

/// What the fleet holds under its declared dynamics, and what no law lets it hold.
fn fleet_line(fleet: &FleetReport) -> String {
    let total = |x: Option<f64>| x.map_or("unbounded".to_string(), fmt_num);
    let verdict = match (fleet.capacity, fleet.any_law) {
        (Some(c), _) if c < fleet.needed => format!(", {} short", fmt_num(fleet.needed - c)),
        _ => String::new(),
    };
    let no_law = match fleet.any_law {
        Some(bound) if bound < fleet.needed => format!(
            "; no law holds it with this fleet: alone, no defender guarantees more than the dash allows (D13), {} in all",
            fmt_num(bound)
        ),
        _ => format!("; what any law could give is at most {} (D13)", total(fleet.any_law)),
    };
    format!(
        "the fleet's capacities under the declared accelerations add up to {} of the {} needed{verdict} (robust-control.md (D10)){no_law}",
        total(fleet.capacity),
        fmt_num(fleet.needed),
    )
}

fn search_line(s: &SearchReport) -> String {
    let what = format!("{} defender(s) for {} gap(s)", s.candidates, s.gaps);
    let margin =
        s.margin.map_or("not every gap covered".to_string(), |m| format!("smallest margin {}", percent(m)));
    match (s.method.as_str(), s.nodes) {
        ("exact", Some(nodes)) => {
            let optimum = if s.margin.is_some() { "the optimum" } else { "no allocation covers every gap" };
            format!("exact search ({nodes} nodes), {what}: {margin} ({optimum})")
        }
        _ => {
            let gave_up = if s.exact_gave_up { ", exact search stopped at its node budget" } else { "" };
            let bound = s.bound.map_or("fewer usable defenders than gaps".to_string(), |b| {
                if b <= 0.0 {
                    "no allocation can cover every gap".to_string()
                } else {
                    format!("no allocation can exceed {}", percent(b))
                }
            });
            format!("heuristic (greedy + local moves{gave_up}), {what}: {margin}; {bound}")
        }
    }
}

/// `; largest tolerable latency ...` for the verdict, empty without assignments.
fn latency_clause(report: &PlanReport) -> String {
    let weakest = report.assignments.iter().min_by(|a, b| a.max_latency.total_cmp(&b.max_latency));
    let Some(a) = weakest else { return String::new() };
    let twice = if a.max_accel.is_some() { "twice " } else { "" };
    let at = match &report.control {
        Some(c) => format!("at the {} period", ms(c.period)),
        None => format!("for a period -> 0, less {twice}the control period"),
    };
    format!("; largest tolerable latency {} {at} ({})", ms(a.max_latency), a.defender)
}

fn verdict(report: &PlanReport) -> String {
    let latency = latency_clause(report);
    let unsafe_ids: Vec<&str> =
        report.assignments.iter().filter(|a| !a.initially_safe).map(|a| a.defender.as_str()).collect();
    if report.feasible {
        let weakest = report.assignments.iter().min_by(|a, b| a.margin.total_cmp(&b.margin));
        let margin = weakest
            .map_or(String::new(), |a| format!(", smallest margin {} ({})", percent(a.margin), a.defender));
        let whole = match report.layers {
            1 => "the whole perimeter".to_string(),
            k => format!("the whole perimeter {k} times over, in {k} layers ({k} intruders at once)"),
        };
        let beyond: f64 = report.beyond.iter().map(|s| s.length).sum();
        let beyond = match (report.partial_layer, beyond > 0.0) {
            (false, _) => String::new(),
            (true, false) => ", and nothing more (the partial layer is empty)".to_string(),
            (true, true) => format!(", and one intruder more on {} of it", fmt_num(beyond)),
        };
        return format!(
            "feasible: {} defender(s) guard {whole}{beyond}{margin}, every one initially safe{latency}",
            report.assignments.len()
        );
    }
    let mut reasons = Vec::new();
    if !report.uncovered.is_empty() {
        let sides: Vec<String> = report.uncovered.iter().map(|s| s.side.to_string()).collect();
        reasons.push(format!("{} stretch(es) uncovered (side {})", report.uncovered.len(), sides.join(", ")));
    }
    if !unsafe_ids.is_empty() {
        reasons.push(format!(
            "not initially safe: {} (the intruder starts inside the detection distance (53)-(54))",
            unsafe_ids.join(", ")
        ));
    }
    if report.layers > 1 {
        reasons.push(layers_short(report));
    }
    format!("INFEASIBLE: {}{latency}", reasons.join("; "))
}

/// For a layered plan that is not feasible: how many intruders the fleet guarantees, and
/// what each layer lacks for all of them.
fn layers_short(report: &PlanReport) -> String {
    let k = report.layers;
    let mut lacks = Vec::new();
    for layer in 0..k {
        let missing: Vec<&StretchReport> = report.uncovered.iter().filter(|s| s.layer == layer).collect();
        if !missing.is_empty() {
            let short: f64 = missing.iter().map(|s| s.shortfall).sum();
            lacks.push(format!(
                "layer {layer} {} stretch(es) uncovered, capacity short {}",
                missing.len(),
                fmt_num(short)
            ));
        }
    }
    let lacks = if lacks.is_empty() { String::new() } else { format!(" ({})", lacks.join(", ")) };
    format!(
        "{k} intruders at once need {k} complete layers{lacks}; this fleet guarantees {} at once",
        report.guaranteed
    )
}
