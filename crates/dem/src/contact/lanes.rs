//! Four f64 lanes for contact laws that evaluate four contacts at once.
//!
//! The scalar Hooke law is bound by the latency of its dependency chain (square root, division,
//! then ≈ 100 dependent operations): the out-of-order window holds little more than one contact,
//! so consecutive contacts hardly overlap (34–47 ns per contact, docs/performance.md). Four
//! contacts in the four lanes of one AVX2 register run the same chain once for all four. The lanes are pulp's safe
//! wrappers over AVX2 (`pulp::x86::V3`, detected at run time; no `unsafe` here); every lane
//! performs exactly the IEEE operations of the scalar law in the same order (no fused
//! multiply–add, no reassociation), so results are bitwise those of the scalar law.
//!
//! [`dispatch`] runs a closure with AVX2 code generation and `Some(Lanes)` where the CPU has
//! it (x86-64-v3: AVX2, FMA, BMI), else with `None` (the caller falls back to the scalar law).

#[cfg(target_arch = "x86_64")]
use pulp::{f64x4, m64x4, x86::V3};
#[cfg(target_arch = "x86_64")]
use std::ops::{Add, Div, Mul, Neg, Sub};

/// The run-time token of the four-lane instructions; only [`dispatch`] creates one.
#[derive(Clone, Copy, Debug)]
pub struct Lanes {
    #[cfg(target_arch = "x86_64")]
    simd: V3,
    #[cfg(not(target_arch = "x86_64"))]
    _never: std::convert::Infallible,
}

/// Run `f` with four-lane instructions where this CPU has them (`Some`), else `f(None)`. `f`
/// should be `#[inline(always)]` so that it is compiled inside the AVX2 context.
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce(Option<Lanes>) -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        return simd.vectorize(
            #[inline(always)]
            move || f(Some(Lanes { simd })),
        );
    }
    f(None)
}

/// [`dispatch`] when `on`, else `f(None)` (the one-contact code, compiled as usual).
#[inline(always)]
pub fn dispatch_if<R>(on: bool, f: impl FnOnce(Option<Lanes>) -> R) -> R {
    if on {
        dispatch(f)
    } else {
        f(None)
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Lanes {
    /// No token exists off x86-64.
    pub fn unreachable(self) -> ! {
        match self._never {}
    }
}

/// Whether [`dispatch`] would use the four-lane instructions on this CPU.
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        V3::try_new().is_some()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Four f64 values in one register.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct F4(V3, f64x4);

/// Lane-wise comparison result.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct M4(V3, m64x4);

#[cfg(target_arch = "x86_64")]
impl Lanes {
    /// Lanes from an array.
    #[inline(always)]
    pub fn load(self, a: [f64; 4]) -> F4 {
        F4(self.simd, f64x4(a[0], a[1], a[2], a[3]))
    }

    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(self, x: f64) -> F4 {
        F4(self.simd, self.simd.splat_f64x4(x))
    }

    /// Lane-wise `if m { a } else { b }`.
    #[inline(always)]
    pub fn select(self, m: M4, a: F4, b: F4) -> F4 {
        F4(self.simd, self.simd.select_f64x4(m.1, a.1, b.1))
    }
}

#[cfg(target_arch = "x86_64")]
impl F4 {
    /// The four values.
    #[inline(always)]
    pub fn get(self) -> [f64; 4] {
        let v = self.1;
        [v.0, v.1, v.2, v.3]
    }

    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        F4(self.0, self.0.sqrt_f64x4(self.1))
    }

    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(self.0, self.0.abs_f64x4(self.1))
    }

    /// Lane-wise `self > o` (false where either is NaN, as the scalar `>`).
    #[inline(always)]
    pub fn gt(self, o: F4) -> M4 {
        M4(self.0, self.0.cmp_gt_f64x4(self.1, o.1))
    }

    /// Lane-wise `self != 0.0` (true where NaN, as the scalar `!=`).
    #[inline(always)]
    pub fn ne_zero(self) -> M4 {
        M4(
            self.0,
            self.0.cmp_not_eq_f64x4(self.1, self.0.splat_f64x4(0.0)),
        )
    }
}

#[cfg(target_arch = "x86_64")]
impl M4 {
    #[inline(always)]
    pub fn and(self, o: M4) -> M4 {
        M4(self.0, self.0.and_m64x4(self.1, o.1))
    }

    /// Whether any lane is true.
    #[inline(always)]
    pub fn any(self) -> bool {
        let m = self.1;
        m.0.is_set() | m.1.is_set() | m.2.is_set() | m.3.is_set()
    }
}

#[cfg(target_arch = "x86_64")]
macro_rules! binop {
    ($tr:ident, $f:ident, $op:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(self.0, self.0.$op(self.1, o.1))
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
binop!(Add, add, add_f64x4);
#[cfg(target_arch = "x86_64")]
binop!(Sub, sub, sub_f64x4);
#[cfg(target_arch = "x86_64")]
binop!(Mul, mul, mul_f64x4);
#[cfg(target_arch = "x86_64")]
binop!(Div, div, div_f64x4);

#[cfg(target_arch = "x86_64")]
impl Neg for F4 {
    type Output = F4;
    /// Sign flip, as the scalar unary minus (not 0 − x, which differs at ±0).
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(self.0, self.0.xor_f64x4(self.1, self.0.splat_f64x4(-0.0)))
    }
}
