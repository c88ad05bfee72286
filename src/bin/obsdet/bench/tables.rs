//! The Markdown tables, in the layout of the paper's Tables II and IV.
use super::record::{Record, BASELINE};
use std::fmt::Write as _;

/// Leading quote lines when the run did not finish, or went on without a
/// vk backend that failed.
fn header(title: &str, r: &Record) -> String {
    let mut s = format!("# {title}\n\n");
    if r.partial {
        writeln!(s, "> partial: {} of {} runs done\n", r.runs_done, r.runs_planned).unwrap();
    }
    for d in &r.dropped {
        writeln!(s, "> dropped: {} ({})\n", d.backend, d.error).unwrap();
    }
    s
}

fn ratio(x: Option<f64>) -> String {
    x.map_or("—".into(), |x| format!("{x:.2}×"))
}

pub fn table_iv(r: &Record) -> String {
    let mut s = header("Table IV: milliseconds per frame", r);
    writeln!(
        s,
        "| log | backend | frames | mean ms | max ms | min ms | speedup vs {BASELINE} | upload ms | compute ms | readback ms |"
    )
    .unwrap();
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for row in &r.table_iv {
        let stage =
            |f: fn(&super::record::Stages) -> f64| row.stages.as_ref().map_or("—".into(), |s| format!("{:.3}", f(s)));
        writeln!(
            s,
            "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |",
            row.log,
            row.backend,
            row.frames,
            row.mean_ms,
            row.max_ms,
            row.min_ms,
            ratio(row.speedup),
            stage(|s| s.upload_ms),
            stage(|s| s.compute_ms),
            stage(|s| s.readback_ms)
        )
        .unwrap();
    }
    s
}

pub fn table_ii(r: &Record) -> String {
    let mut s = header("Table II: throughput, points per millisecond (Eq. 7)", r);
    writeln!(s, "| backend | points/ms | speedup vs {BASELINE} |").unwrap();
    s.push_str("|---|---:|---:|\n");
    for row in &r.table_ii {
        writeln!(s, "| {} | {:.4e} | {} |", row.backend, row.points_per_ms, ratio(row.speedup)).unwrap();
    }
    s
}

pub fn fidelity(r: &Record) -> String {
    let reference = r.reference.as_deref().unwrap_or("-");
    let mut s = header(&format!("Fidelity against {reference}"), r);
    s.push_str(
        "Recall: the reference's obstacle pixels that the backend also marks. Extra: pixels only the backend marks \
         (0 for every projected policy against full).\n\n",
    );
    s.push_str("| log | backend | frames | reference pixels | found | recall % | extra |\n");
    s.push_str("|---|---|---:|---:|---:|---:|---:|\n");
    for row in &r.fidelity {
        writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.3} | {} |",
            row.log,
            row.backend,
            row.frames,
            row.reference_pixels,
            row.found,
            row.recall * 100.0,
            row.extra
        )
        .unwrap();
    }
    s
}
