//! Numbers on the left: `2.0 * x` and `1.0 - x` on a model variable (`x: S`, `S: Scalar`) are
//! `cannot multiply {float} by S` in plain Rust, since `f64` cannot implement `Mul<S>` for every
//! scalar. In the functions of the model generic over the scalar, the macro wraps a float literal
//! on the left of `+`, `-`, `*` or `/` into [`WRAPPER`], a private type of the model module with
//! `Add<S>`, `Sub<S>`, `Mul<S>` and `Div<S>` for every `S: Scalar` (with `Output = S`).
//! Literals elsewhere (method arguments such as `x.powf(2.0)`, both operands literals or `f64`
//! constants, integers) are left as written. A constant of the module
//! declared `const NAME: f64` on the left (`G * x`) is wrapped the same way (rustc's hint for it,
//! `where f64: Mul<S>`, leads nowhere).

use proc_macro2::TokenStream;
use quote::{format_ident, quote};
use syn::spanned::Spanned;
use syn::visit_mut::{self, VisitMut};
use syn::{parse_quote_spanned, BinOp, Expr, ExprBinary, Item, Lit, UnOp};

/// The name of the wrapper type in the expansion.
pub(crate) const WRAPPER: &str = "__OcLiteral";

/// Rewrites the float literals on the left in every generic function of `items`; whether any was.
pub(crate) fn rewrite(items: &mut [Item]) -> bool {
    let constants = items
        .iter()
        .filter_map(|item| match item {
            Item::Const(c) if matches!(&*c.ty, syn::Type::Path(t) if t.path.is_ident("f64")) => {
                Some(c.ident.to_string())
            }
            _ => None,
        })
        .collect();
    let mut visitor = LeftLiterals {
        rewritten: 0,
        constants,
    };
    for item in items {
        if let Item::Fn(f) = item {
            if f.sig.generics.type_params().next().is_some() {
                visitor.visit_block_mut(&mut f.block);
            }
        }
    }
    visitor.rewritten > 0
}

/// The wrapper type and its four operators, for a module in which `rewrite` wrapped a literal.
pub(crate) fn wrapper(rt: &TokenStream) -> TokenStream {
    let w = format_ident!("{}", WRAPPER);
    let ops = [
        (quote!(Add), quote!(add), quote!(rhs + self.0)),
        (quote!(Sub), quote!(sub), quote!(S::from(self.0) - rhs)),
        (quote!(Mul), quote!(mul), quote!(rhs * self.0)),
        (quote!(Div), quote!(div), quote!(S::from(self.0) / rhs)),
    ];
    let impls = ops.iter().map(|(op, method, body)| {
        quote! {
            #[automatically_derived]
            impl<S: #rt::Scalar> ::core::ops::#op<S> for #w {
                type Output = S;
                #[inline(always)]
                fn #method(self, rhs: S) -> S {
                    #body
                }
            }
        }
    });
    quote! {
        /// A float literal on the left of a model variable (`2.0 * x`), wrapped by `#[oc::model]`
        /// so that it combines with any scalar.
        #[doc(hidden)]
        #[derive(Clone, Copy)]
        struct #w(f64);
        #(#impls)*
    }
}

struct LeftLiterals {
    rewritten: usize,
    /// The module's `f64` constants.
    constants: Vec<String>,
}

impl LeftLiterals {
    /// A float literal, or one of the module's `f64` constants (possibly negated).
    fn is_float(&self, e: &Expr) -> bool {
        match e {
            Expr::Path(p) if p.qself.is_none() => p
                .path
                .get_ident()
                .is_some_and(|i| self.constants.iter().any(|c| i == c)),
            Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => self.is_float(&u.expr),
            e => is_float_literal(e),
        }
    }
}

impl VisitMut for LeftLiterals {
    fn visit_expr_binary_mut(&mut self, e: &mut ExprBinary) {
        visit_mut::visit_expr_binary_mut(self, e);
        let arithmetic = matches!(
            e.op,
            BinOp::Add(_) | BinOp::Sub(_) | BinOp::Mul(_) | BinOp::Div(_)
        );
        // Both sides plain `f64` (literals, constants): `f64` arithmetic, left as written.
        if arithmetic
            && self.is_float(&e.left)
            && !self.is_float(&e.right)
            && !is_number_literal(&e.right)
        {
            let lit = &e.left;
            let w = format_ident!("{}", WRAPPER, span = lit.span());
            *e.left = parse_quote_spanned!(lit.span()=> #w(#lit));
            self.rewritten += 1;
        }
    }
}

/// `2.0`, `-0.5`, `1e-3` (not an integer).
fn is_float_literal(e: &Expr) -> bool {
    match e {
        Expr::Lit(l) => matches!(l.lit, Lit::Float(_)),
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => is_float_literal(&u.expr),
        _ => false,
    }
}

/// A float or integer literal, possibly negated.
fn is_number_literal(e: &Expr) -> bool {
    match e {
        Expr::Lit(l) => matches!(l.lit, Lit::Float(_) | Lit::Int(_)),
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => is_number_literal(&u.expr),
        _ => false,
    }
}
