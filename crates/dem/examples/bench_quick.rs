fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1);
    let steps: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(5000);
    let warm: u64 = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let only = args.get(3).cloned().unwrap_or_default();
    for f in [
        "phi030_N1485",
        "phi060_N2970",
        "phi030_N30000",
        "phi060_N30000",
    ] {
        if !only.is_empty() && !f.contains(&only) {
            continue;
        }
        if only.is_empty() && f.contains("30000") {
            continue;
        }
        let t = std::fs::read_to_string(format!("/work/shared/anchors/data/{f}.data")).unwrap();
        let r = jamflow_dem::validate::bench_system(f, &t, warm, steps, threads).unwrap();
        println!("{r:?}");
    }
}
