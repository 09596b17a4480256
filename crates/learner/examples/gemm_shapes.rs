//! GFLOP/s of the matrix products of a DDPG update, per shape, for faer (the learner's
//! product) and other single-threaded f32 GEMMs:
//! `cargo run --release -p herd-learner --features gemm-candidates --example gemm_shapes -- [runs] [ms]`
//! (`--features gemm-candidates-v4` builds the `gemm` crate with its AVX-512 kernels).
//!
//! Candidates: faer's `matmul` (sequential), the `gemm` crate directly, `matrixmultiply`, and
//! OpenBLAS's `cblas_sgemm` through `cblas-sys` (the system `libopenblas`, set to one thread
//! per call). Shapes, all column-major as in crates/learner/src/mlp.rs, for `N` rows:
//! - `fwd  N×k·k×n`: a layer's forward product `Y = X · W` (`k` = the layer's inputs);
//! - `bwd  N×n·(k×n)ᵀ`: the input gradient `dX = dZ · Wᵀ`;
//! - `wgrad (N×k)ᵀ·N×n`: the weight gradient `dW = Xᵀ · dZ`.
//!
//! Every run measures every candidate on every shape for `ms` milliseconds, interleaved; the
//! medians over the runs are printed, with the heap allocations one call of each candidate
//! makes through Rust's allocator (the learner's update must make none). Nothing here is a
//! test.
use std::alloc::{GlobalAlloc, Layout, System};
use std::os::raw::c_int;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use cblas_sys::{CBLAS_LAYOUT, CBLAS_TRANSPOSE, cblas_sgemm};
use faer::{Accum, MatMut, MatRef, Par};

/// The system allocator, counting allocations.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: as for `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[link(name = "openblas")]
unsafe extern "C" {
    fn openblas_set_num_threads(n: c_int);
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Fwd,
    Bwd,
    Wgrad,
}

/// `C (m × n) = op(A) · op(B)` with inner dimension `k`. `Fwd`: `A` is `m × k`, `B` is
/// `k × n`. `Bwd`: `A` is `m × k`, `B` is `n × k` (transposed). `Wgrad`: `A` is `k × m`
/// (transposed), `B` is `k × n`.
#[derive(Clone, Copy, Debug)]
struct Shape {
    op: Op,
    m: usize,
    n: usize,
    k: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Candidate {
    Faer,
    Gemm,
    MatrixMultiply,
    OpenBlas,
}

const CANDIDATES: [Candidate; 4] = [
    Candidate::Faer,
    Candidate::Gemm,
    Candidate::MatrixMultiply,
    Candidate::OpenBlas,
];

fn product(s: &Shape, cand: Candidate, a: &[f32], b: &[f32], c: &mut [f32]) {
    let (m, n, k) = (s.m, s.n, s.k);
    assert!(a.len() == m * k && b.len() == k * n && c.len() == m * n);
    match cand {
        Candidate::Faer => {
            let (lhs, rhs) = match s.op {
                Op::Fwd => (
                    MatRef::from_column_major_slice(a, m, k),
                    MatRef::from_column_major_slice(b, k, n),
                ),
                Op::Bwd => (
                    MatRef::from_column_major_slice(a, m, k),
                    MatRef::from_column_major_slice(b, n, k).transpose(),
                ),
                Op::Wgrad => (
                    MatRef::from_column_major_slice(a, k, m).transpose(),
                    MatRef::from_column_major_slice(b, k, n),
                ),
            };
            faer::linalg::matmul::matmul(
                MatMut::from_column_major_slice_mut(c, m, n),
                Accum::Replace,
                lhs,
                rhs,
                1.0f32,
                Par::Seq,
            );
        }
        Candidate::Gemm => {
            let (m_, k_, n_) = (m as isize, k as isize, n as isize);
            // (column stride, row stride) of the left and right operands.
            let ((lcs, lrs), (rcs, rrs)) = match s.op {
                Op::Fwd => ((m_, 1), (k_, 1)),
                Op::Bwd => ((m_, 1), (1, n_)),
                Op::Wgrad => ((1, k_), (k_, 1)),
            };
            // SAFETY: the strides describe `a`, `b` and `c` within their lengths (asserted
            // above); `c` does not alias the operands. `gemm` computes
            // `c = alpha · c + beta · a · b`; `read_dst = false` ignores `c`'s contents.
            unsafe {
                gemm::gemm(
                    m,
                    n,
                    k,
                    c.as_mut_ptr(),
                    m_,
                    1,
                    false,
                    a.as_ptr(),
                    lcs,
                    lrs,
                    b.as_ptr(),
                    rcs,
                    rrs,
                    0.0f32,
                    1.0f32,
                    false,
                    false,
                    false,
                    gemm::Parallelism::None,
                )
            }
        }
        Candidate::MatrixMultiply => {
            let (m_, k_, n_) = (m as isize, k as isize, n as isize);
            // (row stride, column stride) of A and B.
            let ((rsa, csa), (rsb, csb)) = match s.op {
                Op::Fwd => ((1, m_), (1, k_)),
                Op::Bwd => ((1, m_), (n_, 1)),
                Op::Wgrad => ((k_, 1), (1, k_)),
            };
            // SAFETY: as for `gemm`; `beta = 0` overwrites `c`.
            unsafe {
                matrixmultiply::sgemm(
                    m,
                    k,
                    n,
                    1.0,
                    a.as_ptr(),
                    rsa,
                    csa,
                    b.as_ptr(),
                    rsb,
                    csb,
                    0.0,
                    c.as_mut_ptr(),
                    1,
                    m_,
                )
            }
        }
        Candidate::OpenBlas => {
            let no = CBLAS_TRANSPOSE::CblasNoTrans;
            let tr = CBLAS_TRANSPOSE::CblasTrans;
            let (ta, lda, tb, ldb) = match s.op {
                Op::Fwd => (no, m, no, k),
                Op::Bwd => (no, m, tr, n),
                Op::Wgrad => (tr, k, no, k),
            };
            let i = |v: usize| c_int::try_from(v).expect("dimension fits a C int");
            // SAFETY: column-major operands of the stated leading dimensions, within the
            // slices' lengths (asserted above); `beta = 0` overwrites `c`.
            unsafe {
                cblas_sgemm(
                    CBLAS_LAYOUT::CblasColMajor,
                    ta,
                    tb,
                    i(m),
                    i(n),
                    i(k),
                    1.0,
                    a.as_ptr(),
                    i(lda),
                    b.as_ptr(),
                    i(ldb),
                    0.0,
                    c.as_mut_ptr(),
                    i(m),
                )
            }
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The update's product shapes for `rows` rows: the 256-wide hidden layers, the first
/// layers (28 inputs for the actor, 32 for the critic) and the output layers (4 actions, 1
/// value).
fn shapes(rows: usize) -> Vec<Shape> {
    let h = 256;
    let mut v = Vec::new();
    for k in [28, 32, h] {
        v.push(Shape {
            op: Op::Fwd,
            m: rows,
            n: h,
            k,
        });
    }
    for n in [4, 1] {
        v.push(Shape {
            op: Op::Fwd,
            m: rows,
            n,
            k: h,
        });
    }
    v.push(Shape {
        op: Op::Bwd,
        m: rows,
        n: h,
        k: h,
    });
    v.push(Shape {
        op: Op::Bwd,
        m: rows,
        n: h,
        k: 4,
    });
    v.push(Shape {
        op: Op::Bwd,
        m: rows,
        n: h,
        k: 1,
    });
    v.push(Shape {
        op: Op::Bwd,
        m: rows,
        n: 4,
        k: h,
    });
    for m in [28, 32, h] {
        v.push(Shape {
            op: Op::Wgrad,
            m,
            n: h,
            k: rows,
        });
    }
    v.push(Shape {
        op: Op::Wgrad,
        m: h,
        n: 4,
        k: rows,
    });
    v
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(5);
    let ms: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100.0);
    // SAFETY: a plain setter of OpenBLAS's thread count, called before any product.
    unsafe { openblas_set_num_threads(1) };
    let rows_list: Vec<usize> = {
        let r: Vec<usize> = args.iter().skip(2).filter_map(|s| s.parse().ok()).collect();
        if r.is_empty() {
            vec![128, 256, 1024]
        } else {
            r
        }
    };
    let gemm = if cfg!(feature = "gemm-candidates-v4") {
        "gemm-v4"
    } else {
        "gemm"
    };
    println!(
        "GFLOP/s, one thread, median of {runs} interleaved runs of {ms} ms per candidate and shape (allocations per call)"
    );
    println!(
        "{:28} {:>11} {:>11} {:>11} {:>11}",
        "shape", "faer", gemm, "mmul", "openblas"
    );
    for rows in rows_list {
        for s in shapes(rows) {
            let fill = |len: usize, mul: usize| -> Vec<f32> {
                (0..len)
                    .map(|i| ((i * mul) % 1000) as f32 / 1000.0 - 0.5)
                    .collect()
            };
            let a = fill(s.m * s.k, 7919);
            let b = fill(s.k * s.n, 104_729);
            let mut c = vec![0.0f32; s.m * s.n];
            // The candidates agree (to float tolerance) before they are timed.
            let mut reference = vec![0.0f32; s.m * s.n];
            product(&s, Candidate::Faer, &a, &b, &mut reference);
            for cand in CANDIDATES {
                product(&s, cand, &a, &b, &mut c);
                let worst = c
                    .iter()
                    .zip(&reference)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0f32, f32::max);
                assert!(
                    worst <= 1e-3 * s.k as f32,
                    "{cand:?} disagrees with faer on {s:?} by {worst}"
                );
            }
            // Allocations of one call, after a warm-up call (lazily created buffers excluded).
            let allocs: Vec<u64> = CANDIDATES
                .iter()
                .map(|&cand| {
                    let before = ALLOCATIONS.load(Ordering::Relaxed);
                    product(&s, cand, &a, &b, &mut c);
                    ALLOCATIONS.load(Ordering::Relaxed) - before
                })
                .collect();
            let flop = 2.0 * (s.m * s.n * s.k) as f64;
            let mut rates = vec![Vec::new(); CANDIDATES.len()];
            for _ in 0..runs {
                for (r, cand) in rates.iter_mut().zip(CANDIDATES) {
                    let start = Instant::now();
                    let mut n = 0u64;
                    while start.elapsed().as_secs_f64() * 1e3 < ms {
                        for _ in 0..8 {
                            product(&s, cand, &a, &b, &mut c);
                        }
                        n += 8;
                    }
                    r.push(flop * n as f64 / start.elapsed().as_secs_f64() / 1e9);
                }
            }
            let what = match s.op {
                Op::Fwd => format!("fwd   {}×{}·{}×{}", s.m, s.k, s.k, s.n),
                Op::Bwd => format!("bwd   {}×{}·({}×{})ᵀ", s.m, s.k, s.n, s.k),
                Op::Wgrad => format!("wgrad ({}×{})ᵀ·{}×{}", s.k, s.m, s.k, s.n),
            };
            let cells: Vec<String> = rates
                .into_iter()
                .zip(&allocs)
                .map(|(r, a)| format!("{:7.1} ({a})", median(r)))
                .collect();
            println!("{what:28} {}", cells.join(" "));
        }
    }
}
