//! Matrix products on AMX-BF16 tiles: operands converted from f32 on the fly (`bf16`), f32
//! accumulation inside the tiles, f32 results.
//!
//! Each 32 x 32 block of C is 2 x 2 accumulator tiles (tmm0-3) fed by two A tiles (tmm4-5) and
//! two B tiles (tmm6-7) per 32 k. Every output element is one fixed-order sum whatever the
//! thread count (threads split the blocks of C, never a sum), so results are bit-reproducible.
//! Rust has no AMX intrinsics on stable: the tile instructions are inline `asm!`.

pub use crate::bf16::Precision;
use crate::bf16::{self, Packed, TILE};
use crate::denormals::FlushToZero;
use crate::matmul::{for_column_ranges, store_block, Mat, OutPtr, Output, Side};
use std::arch::asm;
use std::cell::Cell;
use std::sync::OnceLock;

/// Rows (and columns) of C per block: 2 x 2 tiles.
const BLOCK: usize = 2 * TILE;

/// Linux: ask for the AMX tile data state (ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA).
const ARCH_REQ_XCOMP_PERM: libc::c_long = 0x1023;
const XFEATURE_XTILEDATA: libc::c_long = 18;

/// Whether this CPU and kernel run AMX-BF16 products: CPUID AMX-TILE and AMX-BF16, the OS
/// enabling the tile state in XCR0 (bits 17, 18), AVX-512 BF16 for the conversion, and Linux
/// granting this process the tile data state (asked once per process). `SAC_AMX=off` in the
/// environment hides AMX, to run (and test) what a machine without it does.
pub fn available() -> bool {
    static GRANTED: OnceLock<bool> = OnceLock::new();
    *GRANTED.get_or_init(|| {
        let hidden = std::env::var_os("SAC_AMX").is_some_and(|v| v == "off");
        !hidden && cpu_has_amx() && bf16::available() && permission_granted()
    })
}

/// Whether this machine's tiles compute the arithmetic `bf16` defines (one rounded add per
/// product, k in order), checked once per process: random products at both precisions, both
/// outputs, subnormal operands among them, against the FMA kernel bit for bit
/// ([`bf16::gives_the_fma_bits`]). Intel's SDM
/// gives TDPBF16PS's order in two forms (pair by pair; or even and odd lanes summed apart, then
/// combined) and neither has been checked on hardware here, so tiles that sum in another
/// order are not used for `bf16` at all: a run's bits never depend on the CPU it ran on.
pub fn sums_in_the_defined_order() -> bool {
    static FOLLOWS: OnceLock<bool> = OnceLock::new();
    *FOLLOWS
        .get_or_init(|| available() && crate::fma::available() && bf16::gives_the_fma_bits(matmul))
}

fn cpu_has_amx() -> bool {
    use std::arch::x86_64::{__cpuid, __cpuid_count};
    // leaf 7 is read only if the maximum leaf has it
    let leaf7 = (__cpuid(0).eax >= 7).then(|| __cpuid_count(7, 0).edx);
    let osxsave = __cpuid(1).ecx & (1 << 27) != 0;
    let Some(edx) = leaf7 else { return false };
    let (amx_bf16, amx_tile) = (edx & (1 << 22) != 0, edx & (1 << 24) != 0);
    // SAFETY: XGETBV is available when CPUID reports OSXSAVE.
    let xcr0 = osxsave.then(|| unsafe { xcr0() });
    let tile_state = 0b11 << 17;
    amx_bf16 && amx_tile && xcr0.is_some_and(|x| x & tile_state == tile_state)
}

#[target_feature(enable = "xsave")]
unsafe fn xcr0() -> u64 {
    std::arch::x86_64::_xgetbv(0)
}

fn permission_granted() -> bool {
    // SAFETY: arch_prctl with these arguments only changes this process's permitted XSAVE state.
    unsafe {
        libc::syscall(
            libc::SYS_arch_prctl,
            ARCH_REQ_XCOMP_PERM,
            XFEATURE_XTILEDATA,
        ) == 0
    }
}

/// `out (+)= a b` on tiles, `out` dense row-major `a.rows x b.cols`. Caller checks `available()`.
pub fn matmul(
    out: &mut [f32],
    output: Output,
    a: Mat<'_>,
    b: Mat<'_>,
    precision: Precision,
    threads: usize,
) {
    let (m, n) = (a.rows, b.cols);
    assert!(
        out.len() >= m * n && b.rows == a.cols,
        "shapes checked by matmul_with"
    );
    assert!(available(), "this CPU or kernel has no AMX-BF16");
    let (parts_a, parts_b) = precision.parts();
    let (m_blocks, n_blocks) = (m.div_ceil(BLOCK), n.div_ceil(BLOCK));
    PACKED.with_borrow_mut(|(pa, pb)| {
        // packing does not depend on the thread's MXCSR: the conversion flushes subnormals itself
        let mut pack_a = || bf16::pack(a, Side::A, parts_a, 2 * m_blocks, pa);
        let mut pack_b = || bf16::pack(b, Side::B, parts_b, 2 * n_blocks, pb);
        match threads {
            1 => {
                pack_a();
                pack_b();
            }
            _ => _ = rayon::join(pack_a, pack_b),
        }
        let (pa, pb) = (&*pa, &*pb);
        let out = OutPtr(out.as_mut_ptr());
        for_column_ranges(n_blocks, threads, |columns| {
            // the tiles flush subnormals; so does the add into an accumulated output
            let _flush = FlushToZero::enable();
            // SAFETY: each range writes only the columns of its own blocks; shapes were asserted.
            unsafe { blocks(out, output, m, n, pa, pb, columns) }
        });
    });
}

thread_local! {
    /// The packed operands of the last product on this thread (reused buffers).
    static PACKED: std::cell::RefCell<(Packed, Packed)> = Default::default();
    /// Whether this thread has loaded the tile configuration.
    static CONFIGURED: Cell<bool> = const { Cell::new(false) };
}

/// Column blocks `columns` of `out (+)= A B`, over all rows.
unsafe fn blocks(
    out: OutPtr,
    output: Output,
    m: usize,
    n: usize,
    pa: &Packed,
    pb: &Packed,
    columns: std::ops::Range<usize>,
) {
    configure_tiles();
    let mut c = [0.0f32; BLOCK * BLOCK];
    for jb in columns {
        let b = [pb.block(2 * jb), pb.block(2 * jb + 1)];
        for ib in 0..m.div_ceil(BLOCK) {
            let a = [pa.block(2 * ib), pa.block(2 * ib + 1)];
            let (rows, cols) = ((m - ib * BLOCK).min(BLOCK), (n - jb * BLOCK).min(BLOCK));
            let corner = out.0.add(ib * BLOCK * n + jb * BLOCK);
            if rows == BLOCK && cols == BLOCK && output == Output::Overwrite {
                block(a, b, pa.k_tiles, corner, n);
                continue;
            }
            // a block at the edge, or accumulating: through a buffer (the same values)
            block(a, b, pa.k_tiles, c.as_mut_ptr(), BLOCK);
            let start = ib * BLOCK * n + jb * BLOCK;
            store_block(out, output, n, start, (&c, BLOCK), (rows, cols));
        }
    }
}

/// Loads palette 1 with eight 16 x 64-byte tiles, once per thread.
fn configure_tiles() {
    if CONFIGURED.get() {
        return;
    }
    #[repr(C, align(64))]
    struct TileConfig([u8; 64]);
    let mut config = TileConfig([0; 64]);
    config.0[0] = 1; // palette
    for t in 0..8 {
        // bytes per row (u16 at 16 + 2t), rows (u8 at 48 + t)
        config.0[16 + 2 * t..18 + 2 * t].copy_from_slice(&(4 * TILE as u16).to_le_bytes());
        config.0[48 + t] = TILE as u8;
    }
    // SAFETY: `available()` (checked by `matmul`) granted the tile state; the config is valid.
    unsafe { asm!("ldtilecfg [{}]", in(reg) config.0.as_ptr(), options(nostack, readonly)) };
    CONFIGURED.set(true);
}

/// c (32 x 32, rows `ldc` f32 apart) = Σ_k A[2 tiles] B[2 tiles] over `k_tiles` tiles of 32 k.
unsafe fn block(a: [*const u32; 2], b: [*const u32; 2], k_tiles: usize, c: *mut f32, ldc: usize) {
    let stride = 4 * TILE; // bytes per packed tile row
    asm!(
        "tilezero tmm0",
        "tilezero tmm1",
        "tilezero tmm2",
        "tilezero tmm3",
        options(nostack, nomem)
    );
    for kt in 0..k_tiles {
        let at = |p: *const u32| p.add(kt * TILE * TILE);
        asm!(
            // each load follows the last product that reads its tile, so loads overlap products
            "tileloadd tmm4, [{a0} + {s}]",
            "tileloadd tmm6, [{b0} + {s}]",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tileloadd tmm7, [{b1} + {s}]",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tileloadd tmm5, [{a1} + {s}]",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm3, tmm5, tmm7",
            a0 = in(reg) at(a[0]),
            a1 = in(reg) at(a[1]),
            b0 = in(reg) at(b[0]),
            b1 = in(reg) at(b[1]),
            s = in(reg) stride,
            options(nostack, readonly),
        );
    }
    let row = 4 * ldc; // bytes per row of c
    asm!(
        "tilestored [{c0} + {s}], tmm0",
        "tilestored [{c1} + {s}], tmm1",
        "tilestored [{c2} + {s}], tmm2",
        "tilestored [{c3} + {s}], tmm3",
        c0 = in(reg) c,
        c1 = in(reg) c.add(TILE),
        c2 = in(reg) c.add(TILE * ldc),
        c3 = in(reg) c.add(TILE * ldc + TILE),
        s = in(reg) row,
        options(nostack),
    );
}
