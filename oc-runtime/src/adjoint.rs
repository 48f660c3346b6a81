//! Second-order adjoints: exact Hessians of `λᵀF(z)` by forward-over-reverse automatic
//! differentiation of the model's own generic code.
//!
//! Forward-mode second derivatives (num-dual's `Dual2Vec`) carry a full `n×n` Hessian through
//! every operation; for the BlueROV2's RK4 map (`n = 16`) that took 231 µs per interval against
//! 2 µs for the Jacobians (release build). Reverse mode needs only the
//! gradient's cost per direction: each operation the model performs on an [`Adj`] is recorded on
//! a [`Tape`] with its local partial derivatives, evaluated in vector duals
//! `Tan = (value, ∂value/∂z)` of `W` directions (4, 8 or 16, the narrowest that holds the
//! model's `NX + NU`, or 16 and several recordings beyond). The reverse sweep
//!
//! ```text
//! ā_out = λ,   ā_parent += ā_node · ∂node/∂parent     (in Tan arithmetic)
//! ```
//!
//! then gives, at each input `z_j`, `ā_j = ∂(λᵀF)/∂z_j` together with its derivative with
//! respect to `z`: row `j` of the Hessian `∇²(λᵀF)`. The forward values are the vector duals
//! the Jacobians come from, so one recorded evaluation yields `F`, `∂F/∂z` and `∇²(λᵀF)`.
//!
//! The tape is owned by the caller (sized once; recording reuses its memory and does not
//! allocate once the tape has held an evaluation of that length). While [`Tape::record`] runs,
//! a thread-local pointer makes it the tape the [`Adj`] operations write to; an [`Adj`] cannot be
//! created outside a recording. Adding a constant records nothing (the result shares its
//! operand's node: the adjoint flows through unchanged).
//!
//! Every operation of [`Adj`] is `#[inline(always)]`: with plain `#[inline]` the fat-LTO build
//! kept `add`, `mul`, `div` and `sin_cos` as calls that pass 152-byte values through memory. Forced
//! inline, one interval's RK4 map, Jacobians and curvature of the BlueROV2 took 99.6 k instead of
//! 108.5 k instructions (callgrind, release) and about 10 % less time in paired runs, and the full SQP
//! on the first 100 cold problems of `oc bench robustness` 3.51 G instead of 3.68 G. Also measured
//! and not kept: adjoints without `Option` (fewer instructions, 4 % more time: the zeroing of the
//! tangents costs more memory traffic than the branches it saves), and nodes that keep the
//! partials' tangents in a side array (no faster).

use std::cell::Cell;
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

use nalgebra::SVector;
use num_dual::{Derivative, DualNum, DualSVec64, DualStruct, Mappable};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};

/// A value with its derivatives in `W` directions (the Hessian columns of one recording).
pub type Tan<const W: usize> = DualSVec64<W>;

/// No node: a constant (its adjoint is not needed).
const NONE: u32 = u32::MAX;

/// One recorded operation: up to two operands and the partial derivatives with respect to them.
#[derive(Debug, Clone, Copy)]
struct Node<const W: usize> {
    a: u32,
    b: u32,
    da: Tan<W>,
    db: Tan<W>,
}

thread_local! {
    /// The nodes of the tape being recorded on this thread (null outside [`WideTape::record`]),
    /// with the width `W` of their tangents.
    static ACTIVE: Cell<(*mut (), usize)> = const { Cell::new((std::ptr::null_mut(), 0)) };
}

/// Records `node` on the active tape and returns its index.
#[inline(always)]
fn push<const W: usize>(node: Node<W>) -> u32 {
    ACTIVE.with(|t| {
        let (tape, width) = t.get();
        assert!(!tape.is_null(), "an Adj operation outside Tape::record");
        assert_eq!(
            width, W,
            "an Adj of another width than the recording tape's"
        );
        // SAFETY: the pointer is set by `WideTape::<W>::record` (the width checked above) from a
        // `&mut` borrow of the tape's nodes that lives for the whole recording, on this thread,
        // and is reset before it ends.
        let nodes = unsafe { &mut *(tape as *mut Vec<Node<W>>) };
        let i = nodes.len() as u32;
        nodes.push(node);
        i
    })
}

/// The memory of a recording and of its reverse sweep.
#[derive(Debug, Clone, Default)]
pub struct WideTape<const W: usize> {
    nodes: Vec<Node<W>>,
    adj: Vec<Tan<W>>,
}

impl<const W: usize> WideTape<W> {
    /// A tape with room for `ops` operations.
    #[cfg(test)]
    pub fn with_capacity(ops: usize) -> Self {
        Self {
            nodes: Vec::with_capacity(ops),
            adj: Vec::with_capacity(ops),
        }
    }

    /// Room for `more` operations beyond the last recording's (and its reverse sweep).
    pub fn reserve(&mut self, more: usize) {
        let n = self.nodes.len() + more;
        self.nodes.reserve(n.saturating_sub(self.nodes.len()));
        self.adj.reserve(n.saturating_sub(self.adj.len()));
    }

    /// Operations recorded by the last [`Tape::record`].
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Clears the tape and runs `f` with this tape recording every [`Adj`] operation.
    pub fn record<R>(&mut self, f: impl FnOnce() -> R) -> R {
        struct Restore((*mut (), usize));
        impl Drop for Restore {
            fn drop(&mut self) {
                ACTIVE.with(|t| t.set(self.0));
            }
        }
        self.nodes.clear();
        let prev = ACTIVE.with(|t| t.replace((&mut self.nodes as *mut Vec<Node<W>> as *mut (), W)));
        let _restore = Restore(prev);
        f()
    }

    /// The reverse sweep seeded with `ā = weight` at each `(output, weight)`: afterwards
    /// [`Tape::adjoint`] gives `∂(Σ weight·output)/∂node` and its tangent.
    pub fn reverse<'a>(&mut self, seeds: impl IntoIterator<Item = (&'a Adj<W>, f64)>) {
        let n = self.nodes.len();
        self.adj.clear();
        self.adj.resize(n, Tan::<W>::from(0.0));
        for (out, w) in seeds {
            if out.i != NONE {
                self.adj[out.i as usize] += Tan::<W>::from(w);
            }
        }
        let (nodes, adj) = (&self.nodes, &mut self.adj);
        for k in (0..n).rev() {
            let g = adj[k];
            if g.re == 0.0 && g.eps.0.is_none() {
                continue;
            }
            let node = &nodes[k];
            if node.a != NONE {
                adj[node.a as usize] += g * node.da;
            }
            if node.b != NONE {
                adj[node.b as usize] += g * node.db;
            }
        }
    }

    /// The adjoint of `x` after [`Tape::reverse`]: its value is the gradient entry
    /// `∂(λᵀF)/∂x`, its derivative part the Hessian row `∂²(λᵀF)/∂x∂z` (zero for a constant).
    pub fn adjoint(&self, x: &Adj<W>) -> Tan<W> {
        if x.i == NONE {
            Tan::<W>::from(0.0)
        } else {
            self.adj[x.i as usize]
        }
    }
}

/// The dual width of a model with `nz = NX + NU` inputs: the narrowest of 4, 8 and 16 that
/// holds every direction in one recording, 16 (several recordings) beyond. Wider duals than
/// the directions waste work; narrower ones repeat the model's real-part work per recording.
pub(crate) const fn width_for(nz: usize) -> usize {
    if nz <= 4 {
        4
    } else if nz <= 8 {
        8
    } else {
        16
    }
}

/// The memory of second-order recordings ([`crate::integrator::rk4_hessian`] and the output
/// Hessians) at the width the model's `NX + NU` asks for: one tape per width, of which only the
/// one in use allocates.
#[derive(Debug, Clone, Default)]
pub struct Tape {
    w4: WideTape<4>,
    w8: WideTape<8>,
    w16: WideTape<16>,
    /// The width of the last recording.
    active: usize,
    /// Operations to make room for at the first recording of a width.
    hint: usize,
}

impl Tape {
    /// A tape with room for `ops` operations at the width it records with.
    pub fn with_capacity(ops: usize) -> Self {
        Self {
            hint: ops,
            ..Self::default()
        }
    }

    /// Room for `more` operations beyond the last recording's, at its width.
    pub fn reserve(&mut self, more: usize) {
        match self.active {
            4 => self.w4.reserve(more),
            8 => self.w8.reserve(more),
            16 => self.w16.reserve(more),
            _ => self.hint = self.hint.max(more),
        }
    }

    /// Operations of the last recording.
    pub fn len(&self) -> usize {
        match self.active {
            4 => self.w4.len(),
            8 => self.w8.len(),
            16 => self.w16.len(),
            _ => 0,
        }
    }

    /// Whether nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The tape of width `W` (4, 8 or 16), which becomes the active one.
    pub(crate) fn at<const W: usize>(&mut self) -> &mut WideTape<W> {
        self.active = W;
        let hint = self.hint;
        let t: &mut dyn std::any::Any = match W {
            4 => &mut self.w4,
            8 => &mut self.w8,
            _ => &mut self.w16,
        };
        let t: &mut WideTape<W> = t.downcast_mut().expect("the tape's widths are 4, 8 and 16");
        if t.nodes.capacity() < hint {
            t.reserve(hint);
        }
        t
    }
}

/// A scalar whose operations are recorded on the active tape: a forward vector dual and
/// the index of the node that computed it.
#[derive(Clone, Copy)]
pub struct Adj<const W: usize> {
    v: Tan<W>,
    i: u32,
}

impl<const W: usize> fmt::Debug for Adj<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Adj<W>({}, node {})", self.v.re, self.i)
    }
}

impl<const W: usize> fmt::Display for Adj<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.v.re)
    }
}

impl<const W: usize> Adj<W> {
    /// An independent variable with value `value` and forward tangent `e_dir` (no tangent if
    /// `dir >= W`: a variable whose Hessian columns another recording computes).
    pub fn input(value: f64, dir: usize) -> Self {
        let v = if dir < W {
            let mut e = SVector::<f64, W>::zeros();
            e[dir] = 1.0;
            Tan::<W>::new(value, Derivative::some(e))
        } else {
            Tan::<W>::from(value)
        };
        let i = push(Node {
            a: NONE,
            b: NONE,
            da: Tan::<W>::from(0.0),
            db: Tan::<W>::from(0.0),
        });
        Adj { v, i }
    }

    /// A constant (nothing recorded).
    #[inline(always)]
    pub fn constant(value: f64) -> Self {
        Adj {
            v: Tan::<W>::from(value),
            i: NONE,
        }
    }

    /// The forward value and tangent.
    pub fn tangent(&self) -> &Tan<W> {
        &self.v
    }

    /// `g(a)` with `g'(a) = d`.
    #[inline(always)]
    fn unary(a: &Adj<W>, v: Tan<W>, d: Tan<W>) -> Adj<W> {
        if a.i == NONE {
            return Adj { v, i: NONE };
        }
        let i = push(Node {
            a: a.i,
            b: NONE,
            da: d,
            db: Tan::<W>::from(0.0),
        });
        Adj { v, i }
    }

    /// `g(a, b)` with partials `da`, `db`.
    #[inline(always)]
    fn binary(a: &Adj<W>, b: &Adj<W>, v: Tan<W>, da: Tan<W>, db: Tan<W>) -> Adj<W> {
        match (a.i == NONE, b.i == NONE) {
            (true, true) => Adj { v, i: NONE },
            (false, true) => Adj::unary(a, v, da),
            (true, false) => Adj::unary(b, v, db),
            (false, false) => {
                let i = push(Node {
                    a: a.i,
                    b: b.i,
                    da,
                    db,
                });
                Adj { v, i }
            }
        }
    }

    #[inline(always)]
    fn add_(&self, o: &Adj<W>) -> Adj<W> {
        match (self.i == NONE, o.i == NONE) {
            // Adding a constant: the adjoint flows through unchanged, so share the node.
            (false, true) => Adj {
                v: self.v + o.v,
                i: self.i,
            },
            (true, false) => Adj {
                v: self.v + o.v,
                i: o.i,
            },
            _ => Adj::binary(
                self,
                o,
                self.v + o.v,
                Tan::<W>::from(1.0),
                Tan::<W>::from(1.0),
            ),
        }
    }

    #[inline(always)]
    fn sub_(&self, o: &Adj<W>) -> Adj<W> {
        if o.i == NONE {
            return Adj {
                v: self.v - o.v,
                i: self.i,
            };
        }
        Adj::binary(
            self,
            o,
            self.v - o.v,
            Tan::<W>::from(1.0),
            Tan::<W>::from(-1.0),
        )
    }

    #[inline(always)]
    fn mul_(&self, o: &Adj<W>) -> Adj<W> {
        Adj::binary(self, o, self.v * o.v, o.v, self.v)
    }

    #[inline(always)]
    fn div_(&self, o: &Adj<W>) -> Adj<W> {
        let inv = o.v.recip();
        let v = self.v * inv;
        Adj::binary(self, o, v, inv, -(v * inv))
    }

    #[inline(always)]
    fn rem_(&self, o: &Adj<W>) -> Adj<W> {
        // a − b·trunc(a/b): piecewise a − k b.
        let k = (self.v.re / o.v.re).trunc();
        Adj::binary(
            self,
            o,
            self.v - o.v * k,
            Tan::<W>::from(1.0),
            Tan::<W>::from(-k),
        )
    }

    #[inline(always)]
    fn scale_(&self, c: f64) -> Adj<W> {
        Adj::unary(self, self.v * c, Tan::<W>::from(c))
    }
}

// ----- arithmetic with Adj<W>, &Adj<W> and f64 ---------------------------------------------------

macro_rules! binop {
    ($tr:ident, $m:ident, $f:ident, $atr:ident, $am:ident) => {
        impl<const W: usize> $tr<Adj<W>> for Adj<W> {
            type Output = Adj<W>;
            #[inline(always)]
            fn $m(self, o: Adj<W>) -> Adj<W> {
                self.$f(&o)
            }
        }
        impl<'r, const W: usize> $tr<&'r Adj<W>> for Adj<W> {
            type Output = Adj<W>;
            #[inline(always)]
            fn $m(self, o: &'r Adj<W>) -> Adj<W> {
                self.$f(o)
            }
        }
        impl<'r, const W: usize> $tr<&'r Adj<W>> for &'r Adj<W> {
            type Output = Adj<W>;
            #[inline(always)]
            fn $m(self, o: &'r Adj<W>) -> Adj<W> {
                self.$f(o)
            }
        }
        impl<const W: usize> $atr<Adj<W>> for Adj<W> {
            #[inline(always)]
            fn $am(&mut self, o: Adj<W>) {
                *self = self.$f(&o);
            }
        }
        impl<'r, const W: usize> $atr<&'r Adj<W>> for Adj<W> {
            #[inline(always)]
            fn $am(&mut self, o: &'r Adj<W>) {
                *self = self.$f(o);
            }
        }
        impl<const W: usize> $atr<f64> for Adj<W> {
            #[inline(always)]
            fn $am(&mut self, o: f64) {
                *self = $tr::$m(*self, o);
            }
        }
    };
}

binop!(Add, add, add_, AddAssign, add_assign);
binop!(Sub, sub, sub_, SubAssign, sub_assign);
binop!(Mul, mul, mul_, MulAssign, mul_assign);
binop!(Div, div, div_, DivAssign, div_assign);
binop!(Rem, rem, rem_, RemAssign, rem_assign);

impl<const W: usize> Add<f64> for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn add(self, o: f64) -> Adj<W> {
        Adj {
            v: self.v + o,
            i: self.i,
        }
    }
}

impl<const W: usize> Sub<f64> for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn sub(self, o: f64) -> Adj<W> {
        Adj {
            v: self.v - o,
            i: self.i,
        }
    }
}

impl<const W: usize> Mul<f64> for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn mul(self, o: f64) -> Adj<W> {
        self.scale_(o)
    }
}

impl<const W: usize> Div<f64> for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn div(self, o: f64) -> Adj<W> {
        self.scale_(1.0 / o)
    }
}

impl<const W: usize> Rem<f64> for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn rem(self, o: f64) -> Adj<W> {
        self.rem_(&Adj::constant(o))
    }
}

impl<const W: usize> Neg for Adj<W> {
    type Output = Adj<W>;
    #[inline(always)]
    fn neg(self) -> Adj<W> {
        self.scale_(-1.0)
    }
}

impl<const W: usize> PartialEq for Adj<W> {
    #[inline(always)]
    fn eq(&self, o: &Adj<W>) -> bool {
        self.v.re == o.v.re
    }
}

impl<const W: usize> PartialOrd for Adj<W> {
    #[inline(always)]
    fn partial_cmp(&self, o: &Adj<W>) -> Option<std::cmp::Ordering> {
        self.v.re.partial_cmp(&o.v.re)
    }
}

impl<const W: usize> PartialEq<f64> for Adj<W> {
    #[inline(always)]
    fn eq(&self, o: &f64) -> bool {
        self.v.re == *o
    }
}

impl<const W: usize> PartialOrd<f64> for Adj<W> {
    #[inline(always)]
    fn partial_cmp(&self, o: &f64) -> Option<std::cmp::Ordering> {
        self.v.re.partial_cmp(o)
    }
}

impl<const W: usize> From<f64> for Adj<W> {
    #[inline(always)]
    fn from(v: f64) -> Self {
        Adj::constant(v)
    }
}

impl<const W: usize> Zero for Adj<W> {
    #[inline(always)]
    fn zero() -> Self {
        Adj::constant(0.0)
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.v.re == 0.0
    }
}

impl<const W: usize> One for Adj<W> {
    #[inline(always)]
    fn one() -> Self {
        Adj::constant(1.0)
    }
}

impl<const W: usize> Num for Adj<W> {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        f64::from_str_radix(s, radix).map(Adj::constant)
    }
}

impl<const W: usize> Signed for Adj<W> {
    #[inline(always)]
    fn abs(&self) -> Self {
        // By the sign bit, as num-dual's duals: x·|x| stays smooth at 0.
        let s = if self.v.re.is_sign_negative() {
            -1.0
        } else {
            1.0
        };
        Adj::unary(self, self.v * s, Tan::<W>::from(s))
    }
    fn abs_sub(&self, o: &Self) -> Self {
        if self.v.re > o.v.re {
            self.sub_(o)
        } else {
            Adj::constant(0.0)
        }
    }
    fn signum(&self) -> Self {
        Adj::constant(self.v.re.signum())
    }
    fn is_positive(&self) -> bool {
        self.v.re.is_sign_positive()
    }
    fn is_negative(&self) -> bool {
        self.v.re.is_sign_negative()
    }
}

impl<const W: usize> Inv for Adj<W> {
    type Output = Adj<W>;
    fn inv(self) -> Adj<W> {
        self.recip()
    }
}

impl<const W: usize> Sum for Adj<W> {
    fn sum<I: Iterator<Item = Adj<W>>>(iter: I) -> Adj<W> {
        iter.fold(Adj::constant(0.0), |a, b| a + b)
    }
}

impl<'a, const W: usize> Sum<&'a Adj<W>> for Adj<W> {
    fn sum<I: Iterator<Item = &'a Adj<W>>>(iter: I) -> Adj<W> {
        iter.fold(Adj::constant(0.0), |a, b| a + b)
    }
}

impl<const W: usize> Product for Adj<W> {
    fn product<I: Iterator<Item = Adj<W>>>(iter: I) -> Adj<W> {
        iter.fold(Adj::constant(1.0), |a, b| a * b)
    }
}

impl<'a, const W: usize> Product<&'a Adj<W>> for Adj<W> {
    fn product<I: Iterator<Item = &'a Adj<W>>>(iter: I) -> Adj<W> {
        iter.fold(Adj::constant(1.0), |a, b| a * b)
    }
}

impl<const W: usize> FromPrimitive for Adj<W> {
    fn from_i64(n: i64) -> Option<Self> {
        Some(Adj::constant(n as f64))
    }
    fn from_u64(n: u64) -> Option<Self> {
        Some(Adj::constant(n as f64))
    }
    #[inline(always)]
    fn from_f64(n: f64) -> Option<Self> {
        Some(Adj::constant(n))
    }
}

impl<const W: usize> DualStruct for Adj<W> {
    type Real = f64;
    type Inner = f64;
    #[inline(always)]
    fn re(&self) -> f64 {
        self.v.re
    }
    #[inline(always)]
    fn from_inner(inner: &f64) -> Self {
        Adj::constant(*inner)
    }
}

impl<const W: usize> Mappable<Adj<W>> for Adj<W> {
    type Output<O> = O;
    fn map_dual<M: FnOnce(Adj<W>) -> O, O>(self, f: M) -> O {
        f(self)
    }
}

/// `fn name(&self) -> Self` from the value `v` and the derivative `d` in terms of the operand
/// `a` and the value `v` (both [`Tan`]).
macro_rules! unary {
    ($name:ident, |$a:ident, $v:ident| $value:expr, $deriv:expr) => {
        #[inline(always)]
        fn $name(&self) -> Self {
            let $a = self.v;
            let $v: Tan<W> = $value;
            Adj::unary(self, $v, $deriv)
        }
    };
}

impl<const W: usize> DualNum for Adj<W> {
    type Primitive = f64;
    const NDERIV: usize = 2;
    type InnerDual = f64;

    #[inline(always)]
    fn from_re(re: f64) -> Self {
        Adj::constant(re)
    }

    #[inline(always)]
    fn scale(self, factor: &f64) -> Self {
        self.scale_(*factor)
    }

    unary!(recip, |a, v| a.recip(), -(v * v));
    unary!(sqrt, |a, v| a.sqrt(), v.recip() * 0.5);
    unary!(cbrt, |a, v| a.cbrt(), v / (a * 3.0));
    unary!(exp, |a, v| a.exp(), v);
    unary!(exp2, |a, v| a.exp2(), v * std::f64::consts::LN_2);
    unary!(exp_m1, |a, v| a.exp_m1(), a.exp());
    unary!(ln, |a, v| a.ln(), a.recip());
    unary!(log2, |a, v| a.log2(), (a * std::f64::consts::LN_2).recip());
    unary!(
        log10,
        |a, v| a.log10(),
        (a * std::f64::consts::LN_10).recip()
    );
    unary!(ln_1p, |a, v| a.ln_1p(), (a + 1.0).recip());
    unary!(sin, |a, v| a.sin(), a.cos());
    unary!(cos, |a, v| a.cos(), -a.sin());
    unary!(tan, |a, v| a.tan(), v * v + 1.0);
    unary!(asin, |a, v| a.asin(), (-(a * a) + 1.0).sqrt().recip());
    unary!(acos, |a, v| a.acos(), -(-(a * a) + 1.0).sqrt().recip());
    unary!(atan, |a, v| a.atan(), (a * a + 1.0).recip());
    unary!(sinh, |a, v| a.sinh(), a.cosh());
    unary!(cosh, |a, v| a.cosh(), a.sinh());
    unary!(tanh, |a, v| a.tanh(), -(v * v) + 1.0);
    unary!(asinh, |a, v| a.asinh(), (a * a + 1.0).sqrt().recip());
    unary!(acosh, |a, v| a.acosh(), (a * a - 1.0).sqrt().recip());
    unary!(atanh, |a, v| a.atanh(), (-(a * a) + 1.0).recip());

    #[inline(always)]
    fn powi(&self, n: i32) -> Self {
        match n {
            0 => Adj::constant(1.0),
            1 => *self,
            2 => self.mul_(self),
            _ => {
                let a = self.v;
                Adj::unary(self, a.powi(n), a.powi(n - 1) * f64::from(n))
            }
        }
    }

    fn powf(&self, n: f64) -> Self {
        if n == 0.0 {
            return Adj::constant(1.0);
        }
        if n == 1.0 {
            return *self;
        }
        let a = self.v;
        Adj::unary(self, a.powf(n), a.powf(n - 1.0) * n)
    }

    fn log(&self, base: f64) -> Self {
        let a = self.v;
        Adj::unary(self, a.log(base), (a * base.ln()).recip())
    }

    #[inline(always)]
    fn sin_cos(&self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (Adj::unary(self, s, c), Adj::unary(self, c, -s))
    }

    #[inline(always)]
    fn atan2(&self, other: Self) -> Self {
        // ∂/∂y atan2(y, x) = x / (x² + y²), ∂/∂x = −y / (x² + y²).
        let (y, x) = (self.v, other.v);
        let r2 = (x * x + y * y).recip();
        Adj::binary(self, &other, y.atan2(x), x * r2, -(y * r2))
    }

    fn sph_j0(&self) -> Self {
        if self.v.re.abs() < f64::EPSILON {
            -(*self * *self) / 6.0 + 1.0
        } else {
            self.sin() / *self
        }
    }

    fn sph_j1(&self) -> Self {
        if self.v.re.abs() < f64::EPSILON {
            *self / 3.0
        } else {
            let (s, c) = self.sin_cos();
            let rec = self.recip();
            (s * rec - c) * rec
        }
    }

    fn sph_j2(&self) -> Self {
        if self.v.re.abs() < f64::EPSILON {
            *self * *self / 15.0
        } else {
            let (s, c) = self.sin_cos();
            let s2 = *self * *self;
            ((-s2 + 3.0) * s - *self * c * 3.0) / (*self * s2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The tests record at the BlueROV2's width.
    type Tape = WideTape<16>;
    type Tan = super::Tan<16>;
    type Adj = super::Adj<16>;

    /// A function using every kind of operation the models use, generic over the scalar.
    fn f<S: crate::Scalar>(x: S, y: S) -> S {
        let (s, c) = x.sin_cos();
        s * y.powi(2) + (x * y).exp() / (x * x + 1.0) + y.atan2(x) + x.abs() * x
            - c.sqrt() * y.tanh()
            + (y * y + 2.0).ln() * x.powi(3)
            - (x - y * 0.5) / (y.cos() + 3.0)
    }

    /// Gradient and Hessian against num-dual's forward-mode second derivatives (`Dual2Vec`),
    /// an independent implementation of the same rules.
    #[test]
    fn gradient_and_hessian_match_forward_mode_second_derivatives() {
        use num_dual::Dual2SVec64;
        for (x0, y0) in [(0.7, -1.3), (-0.4, 0.9), (1.1, 2.0)] {
            let mut tape = Tape::with_capacity(64);
            let (x, y, v) = tape.record(|| {
                let x = Adj::input(x0, 0);
                let y = Adj::input(y0, 1);
                (x, y, f(x, y))
            });
            tape.reverse([(&v, 1.0)]);
            let xd = Dual2SVec64::<2>::from_re(x0).derivative(0);
            let yd = Dual2SVec64::<2>::from_re(y0).derivative(1);
            let r = f(xd, yd);
            let g = r.v1.0.expect("gradient");
            let h = r.v2.0.expect("hessian");
            let (ax, ay) = (tape.adjoint(&x), tape.adjoint(&y));
            assert!((v.tangent().re - r.re).abs() < 1e-14);
            let row = |t: &Tan, j: usize| t.eps.0.map_or(0.0, |e| e[j]);
            for (got, want) in [
                (ax.re, g[0]),
                (ay.re, g[1]),
                (row(&ax, 0), h[(0, 0)]),
                (row(&ax, 1), h[(0, 1)]),
                (row(&ay, 0), h[(1, 0)]),
                (row(&ay, 1), h[(1, 1)]),
            ] {
                assert!(
                    (got - want).abs() < 1e-12 * (1.0 + want.abs()),
                    "{got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn constants_record_nothing_and_adding_them_shares_the_node() {
        let mut tape = Tape::with_capacity(8);
        let (x, y) = tape.record(|| {
            let x = Adj::input(2.0, 0);
            let c = Adj::constant(3.0) * 4.0 + 1.0;
            (x, x + c - 5.0)
        });
        assert_eq!(tape.len(), 1);
        tape.reverse([(&y, 2.0)]);
        assert_eq!(tape.adjoint(&x).re, 2.0);
    }
}
