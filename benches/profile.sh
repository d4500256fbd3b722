#!/usr/bin/env bash
# Reproduces the "Floor" numbers of benches/README.md: callgrind instruction counts of one evaluation of the
# Sec. 5 objective (200-step RK4) and their split, wall times, the clock rate and the vector units' throughput.
# Needs cargo, valgrind and python3. Builds a small driver outside the repository:
#   PROF_DIR (default /tmp/hoprs-prof) holds its sources and callgrind files, CARGO_TARGET_DIR (default
#   /tmp/prof-target) its build. Usage: bash benches/profile.sh [count|time|all]   (default all)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${PROF_DIR:-/tmp/hoprs-prof}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-/tmp/prof-target}
what=${1:-all}
mkdir -p "$work/src"
cat > "$work/Cargo.toml" <<EOF
[package]
name = "prof"
version = "0.1.0"
edition = "2021"

[dependencies]
hoprs = { path = "$root" }

[profile.release]
lto = "fat"
codegen-units = 1
debug = true

[workspace]
EOF
cat > "$work/src/main.rs" <<'EOF'
//! One evaluation of the Sec. 5 objective (200-step RK4) under callgrind and the clock; see benches/README.md.
//! prof count WHAT N | time WHAT N | steps N | clock N | tput N, WHAT = cost | dispatch | portable | energy.
use std::arch::asm;
use std::hint::black_box;
use std::time::Instant;

use hoprs::{flight, Objective, Planner, Problem};

const LAMBDA: [f64; 8] = [-0.0525, -0.2302, -0.2583, -0.2213, 0.3034, 0.123, 0.0298, -0.2139];

/// Median over `repeats` of `f()`.
fn median(repeats: usize, mut f: impl FnMut() -> f64) -> f64 {
    let mut v: Vec<f64> = (0..repeats).map(|_| f()).collect();
    v.sort_by(f64::total_cmp);
    v[repeats / 2]
}

/// ns per instruction of a loop of independent vector instructions.
macro_rules! tput {
    ($n:expr, $name:expr, $($ins:literal),+) => {{
        let count = [$($ins),+].len() as f64;
        let ns = median(9, || {
            let mut trips = $n as u64;
            let t = Instant::now();
            // SAFETY: register-only arithmetic; every register written is declared clobbered.
            unsafe {
                asm!("vpcmpeqd ymm9, ymm9, ymm9", "vpsrlq ymm9, ymm9, 2", "vmovapd ymm0, ymm9",
                     "2:", $($ins),+, "dec {n}", "jnz 2b", "vzeroupper", n = inout(reg) trips,
                     out("xmm0") _, out("xmm1") _, out("xmm2") _, out("xmm3") _, out("xmm4") _,
                     out("xmm5") _, out("xmm6") _, out("xmm7") _, out("xmm8") _, out("xmm9") _);
            }
            black_box(trips);
            t.elapsed().as_secs_f64() * 1e9 / ($n as f64 * count)
        });
        println!("{:<26} {ns:.4} ns/instruction", $name);
    }};
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map_or("count", String::as_str);
    let what = args.get(2).map_or("cost", String::as_str).to_owned();
    let n: usize = args.get(3).or(args.get(2)).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let problem = Problem::default();
    let planner = Planner::new(problem.clone()).unwrap();
    let spline = planner.basis().spline().unwrap();
    let (robot, start) = (problem.robot, problem.start);
    let call = |x: &[f64], steps: usize| -> f64 {
        match what.as_str() {
            "cost" => planner.cost(x),
            "energy" => planner.energy(x),
            "dispatch" | "portable" => {
                let (v1, v2) = planner.split(x);
                let f = if what == "portable" { flight::final_state_portable } else { flight::final_state };
                f(&robot, spline, v1, v2, start, steps).z
            }
            _ => panic!("WHAT is cost | dispatch | portable | energy"),
        }
    };
    let mut acc = 0.0;
    match mode {
        "count" => {
            for _ in 0..n {
                acc += call(black_box(&LAMBDA), 200);
            }
        }
        "time" => {
            for _ in 0..n {
                acc += call(black_box(&LAMBDA), 200);
            }
            let ns = median(15, || {
                let t = Instant::now();
                for _ in 0..n {
                    acc += call(black_box(&LAMBDA), 200);
                }
                t.elapsed().as_secs_f64() * 1e9 / n as f64
            });
            println!("{what}: {ns:.1} ns/call (median of 15 x {n})");
        }
        "steps" => {
            for steps in [200usize, 400, 800, 1600, 3200] {
                let reps = n * 200 / steps;
                let ns = median(15, || {
                    let t = Instant::now();
                    for _ in 0..reps {
                        acc += call(black_box(&LAMBDA), steps);
                    }
                    t.elapsed().as_secs_f64() * 1e9 / reps as f64
                });
                println!("{what} {steps:5} steps: {ns:8.1} ns/call");
            }
        }
        "clock" => {
            // 4 dependent imuls per trip (latency 3 cycles each); the loop counter runs alongside.
            let ghz = 1.0 / median(15, || {
                let (mut x, mut trips) = (black_box(3u64), n as u64);
                let t = Instant::now();
                // SAFETY: integer register arithmetic only.
                unsafe {
                    asm!("2:", "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}", "imul {x}, {x}",
                         "dec {n}", "jnz 2b", x = inout(reg) x, n = inout(reg) trips);
                }
                black_box((x, trips));
                t.elapsed().as_secs_f64() * 1e9 / (n as f64 * 12.0)
            });
            println!("imul chain: {ghz:.3} GHz");
            let (c, mut x) = (black_box(1e-9), black_box(1.0f64));
            let add = median(15, || {
                let t = Instant::now();
                for _ in 0..n {
                    x += c;
                }
                t.elapsed().as_secs_f64() * 1e9 / n as f64
            });
            let (c, mut y) = (black_box(1.000_000_000_1f64), black_box(1.0f64));
            let mul = median(15, || {
                let t = Instant::now();
                for _ in 0..n {
                    y *= c;
                }
                t.elapsed().as_secs_f64() * 1e9 / n as f64
            });
            acc += black_box(x) + black_box(y);
            println!("f64 add chain: {add:.4} ns = {:.2} cycles; f64 mul chain: {mul:.4} ns = {:.2} cycles",
                     add * ghz, mul * ghz);
        }
        "tput" => {
            tput!(n, "vdivsd (1 lane)", "vdivsd xmm1, xmm0, xmm9", "vdivsd xmm2, xmm0, xmm9",
                  "vdivsd xmm3, xmm0, xmm9", "vdivsd xmm4, xmm0, xmm9");
            tput!(n, "vdivpd xmm (2 lanes)", "vdivpd xmm1, xmm0, xmm9", "vdivpd xmm2, xmm0, xmm9",
                  "vdivpd xmm3, xmm0, xmm9", "vdivpd xmm4, xmm0, xmm9");
            tput!(n, "vdivpd ymm (4 lanes)", "vdivpd ymm1, ymm0, ymm9", "vdivpd ymm2, ymm0, ymm9",
                  "vdivpd ymm3, ymm0, ymm9", "vdivpd ymm4, ymm0, ymm9");
            tput!(n, "vdivpd zmm (8 lanes)", "vdivpd zmm1, zmm0, zmm9", "vdivpd zmm2, zmm0, zmm9",
                  "vdivpd zmm3, zmm0, zmm9", "vdivpd zmm4, zmm0, zmm9");
            tput!(n, "vmulpd ymm", "vmulpd ymm1, ymm0, ymm9", "vmulpd ymm2, ymm0, ymm9",
                  "vmulpd ymm3, ymm0, ymm9", "vmulpd ymm4, ymm0, ymm9", "vmulpd ymm5, ymm0, ymm9",
                  "vmulpd ymm6, ymm0, ymm9", "vmulpd ymm7, ymm0, ymm9", "vmulpd ymm8, ymm0, ymm9");
            tput!(n, "vaddpd ymm", "vaddpd ymm1, ymm0, ymm9", "vaddpd ymm2, ymm0, ymm9",
                  "vaddpd ymm3, ymm0, ymm9", "vaddpd ymm4, ymm0, ymm9", "vaddpd ymm5, ymm0, ymm9",
                  "vaddpd ymm6, ymm0, ymm9", "vaddpd ymm7, ymm0, ymm9", "vaddpd ymm8, ymm0, ymm9");
            tput!(n, "vmulpd+vaddpd ymm (1:1)", "vmulpd ymm1, ymm0, ymm9", "vaddpd ymm2, ymm0, ymm9",
                  "vmulpd ymm3, ymm0, ymm9", "vaddpd ymm4, ymm0, ymm9", "vmulpd ymm5, ymm0, ymm9",
                  "vaddpd ymm6, ymm0, ymm9", "vmulpd ymm7, ymm0, ymm9", "vaddpd ymm8, ymm0, ymm9");
            tput!(n, "vmulpd+vaddpd zmm (1:1)", "vmulpd zmm1, zmm0, zmm9", "vaddpd zmm2, zmm0, zmm9",
                  "vmulpd zmm3, zmm0, zmm9", "vaddpd zmm4, zmm0, zmm9", "vmulpd zmm5, zmm0, zmm9",
                  "vaddpd zmm6, zmm0, zmm9", "vmulpd zmm7, zmm0, zmm9", "vaddpd zmm8, zmm0, zmm9");
        }
        _ => panic!("MODE is count | time | steps | clock | tput"),
    }
    black_box(acc);
}
EOF
(cd "$work" && cargo build --release --quiet)
bin=$CARGO_TARGET_DIR/release/prof

if [ "$what" = all ] || [ "$what" = count ]; then
    # Instructions: N = 1000 and 2000 evaluations; the difference / 1000 removes start-up. Under valgrind
    # (no AVX-512) the dispatched build is final_state_avx2, with the theta kernel, the pieces and the interval
    # loop inlined into it (since the one-build change; the README's split table is from before it).
    for call in cost dispatch portable energy; do
        for n in 1000 2000; do
            valgrind --tool=callgrind --callgrind-out-file="$work/cg.$call.$n" "$bin" count "$call" "$n" \
                >/dev/null 2>&1
        done
    done
    python3 - "$work" <<'EOF'
import collections, re, subprocess, sys

def split(path):
    out = subprocess.run(["callgrind_annotate", "--auto=no", "--inclusive=no", "--threshold=100", path],
                         capture_output=True, text=True, check=True).stdout
    parts = collections.Counter()
    for line in out.splitlines():
        m = re.match(r"\s*([\d,]+) \([^)]*\)\s+(\S+?):(.*?)( \[.*\])?$", line)
        if not m or "PROGRAM TOTALS" in line:
            continue
        count, source, function = int(m.group(1).replace(",", "")), m.group(2), m.group(3)
        if re.search(r"final_state_(avx2|avx512|portable)", function) and re.search(r"/(basis|zip|arith)\.rs$", source):
            part = "cubic pieces (SplineBasis::piece, inlined)"
        elif re.search(r"final_state_(avx2|avx512|portable)", function):
            part = "theta kernel and interval loop (" + function.split("::")[-1] + ")"
        elif "energy" in function:
            part = "energy (Gram quadratic form)"
        else:
            part = "rest (Planner::cost, penalty, driver loop, libc)"
        parts[part] += count
    return parts

work = sys.argv[1]
for call in ["cost", "dispatch", "portable", "energy"]:
    a, b = split(f"{work}/cg.{call}.1000"), split(f"{work}/cg.{call}.2000")
    per = {k: (b[k] - a[k]) / 1000 for k in b}
    total = sum(per.values())
    print(f"{call}: {total:.0f} instructions per call")
    for k, v in sorted(per.items(), key=lambda kv: -kv[1]):
        if v >= 1:
            print(f"  {v:7.0f}  {100 * v / total:5.1f}%  {k}")
EOF
fi

if [ "$what" = all ] || [ "$what" = time ]; then
    "$bin" clock 100000000
    "$bin" tput 10000000
    for call in cost dispatch portable energy; do "$bin" time "$call" 200000; done
    "$bin" steps dispatch 100000
    "$bin" steps portable 100000
fi
