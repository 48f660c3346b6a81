//! The attribute grammar of a model: the macro's arguments, the struct markers and the field
//! attributes `#[bounds(lower, upper)]`, `#[default(value)]`, `#[angle]` and, on constraint
//! rows, `#[lower(value)]`, `#[upper(value)]` and `#[soft(l1 = …, l2 = …)]`.

use proc_macro2::Span;
use syn::punctuated::Punctuated;
use syn::{Attribute, Expr, Lit, Token, UnOp};

use crate::ctxt::Ctxt;

/// What a marked struct of the model declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    States,
    Controls,
    Params,
    Output,
    TerminalOutput,
    PathConstraints,
    TerminalConstraints,
}

impl Role {
    pub(crate) const ALL: [Role; 7] = [
        Role::States,
        Role::Controls,
        Role::Params,
        Role::Output,
        Role::TerminalOutput,
        Role::PathConstraints,
        Role::TerminalConstraints,
    ];

    /// Whether the struct's fields are constraint rows.
    pub(crate) fn is_constraints(self) -> bool {
        matches!(self, Role::PathConstraints | Role::TerminalConstraints)
    }

    pub(crate) fn marker(self) -> &'static str {
        match self {
            Role::States => "states",
            Role::Controls => "controls",
            Role::Params => "params",
            Role::Output => "output",
            Role::TerminalOutput => "terminal_output",
            Role::PathConstraints => "path_constraints",
            Role::TerminalConstraints => "terminal_constraints",
        }
    }

    /// What one field of such a struct is called in messages.
    pub(crate) fn noun(self) -> &'static str {
        match self {
            Role::States => "state",
            Role::Controls => "control",
            Role::Params => "parameter slot",
            Role::Output => "output",
            Role::TerminalOutput => "terminal output",
            Role::PathConstraints => "path constraint",
            Role::TerminalConstraints => "terminal constraint",
        }
    }

    /// The struct marker `attr` names, if it is one.
    pub(crate) fn of_marker(attr: &Attribute) -> Option<Role> {
        Role::ALL
            .into_iter()
            .find(|r| attr.path().is_ident(r.marker()))
    }
}

/// Arguments of `#[oc::model(...)]`.
pub(crate) struct ModelArgs {
    /// RK4 substeps per shooting interval.
    pub(crate) substeps: usize,
    /// The path the expansion names the runtime by: `::oc` unless `crate = "…"` says otherwise
    /// (as serde's `#[serde(crate = "…")]`, for a crate that reaches oc through a re-export).
    pub(crate) krate: syn::Path,
}

pub(crate) fn parse_model_args(cx: &Ctxt, args: proc_macro2::TokenStream) -> ModelArgs {
    let mut out = ModelArgs {
        substeps: 1,
        krate: syn::parse_quote!(::oc),
    };
    if args.is_empty() {
        return out;
    }
    let (mut substeps_seen, mut crate_seen) = (false, false);
    let parser = syn::meta::parser(|meta| {
        if meta.path.is_ident("substeps") {
            once(&meta, &mut substeps_seen)?;
            let lit: syn::LitInt = meta.value()?.parse()?;
            let n: usize = lit.base10_parse()?;
            if n == 0 {
                return Err(syn::Error::new_spanned(
                    lit,
                    "`substeps` must be at least 1",
                ));
            }
            out.substeps = n;
            Ok(())
        } else if meta.path.is_ident("crate") {
            once(&meta, &mut crate_seen)?;
            let lit: syn::LitStr = meta.value()?.parse()?;
            out.krate = crate_path(&lit)?;
            Ok(())
        } else {
            Err(meta.error(
                "unknown model argument; expected `substeps = <integer>` or `crate = \"<path>\"`",
            ))
        }
    });
    if let Err(e) = syn::parse::Parser::parse2(parser, args) {
        cx.syn_error(e);
    }
    out
}

/// An error at the argument's name if it was given before.
fn once(meta: &syn::meta::ParseNestedMeta, seen: &mut bool) -> syn::Result<()> {
    if std::mem::replace(seen, true) {
        let name = quote::ToTokens::to_token_stream(&meta.path).to_string();
        return Err(meta.error(format!("duplicate model argument `{name}`")));
    }
    Ok(())
}

/// The value of `crate = "…"`: a plain path (`::oc`, `my_reexport::oc`, `crate::oc`), without
/// generic arguments. Errors point at the string.
fn crate_path(lit: &syn::LitStr) -> syn::Result<syn::Path> {
    let bad = |why: &str| {
        syn::Error::new_spanned(
            lit,
            format!(
                "`crate` must be the path of the oc crate, such as `crate = \"::my_reexport::oc\"`; {why}"
            ),
        )
    };
    let path: syn::Path = lit
        .parse()
        .map_err(|_| bad(&format!("`{}` is not a path", lit.value())))?;
    if path
        .segments
        .iter()
        .any(|s| !matches!(s.arguments, syn::PathArguments::None))
    {
        return Err(bad("it takes no generic arguments"));
    }
    Ok(path)
}

/// `#[bounds(lower, upper)]` of a control.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bounds {
    pub(crate) lower: f64,
    pub(crate) upper: f64,
    pub(crate) span: Span,
}

/// `#[lower(value)]` or `#[upper(value)]` of a constraint row.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OneBound {
    pub(crate) value: f64,
    pub(crate) span: Span,
}

/// `#[soft(l1 = …, l2 = …)]` of a constraint row: the default slack penalty of its sides.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Soft {
    pub(crate) l1: f64,
    pub(crate) l2: f64,
    pub(crate) span: Span,
}

/// The attributes of one field, as far as the model grammar is concerned.
#[derive(Default)]
pub(crate) struct FieldAttrs {
    pub(crate) docs: Vec<String>,
    pub(crate) bounds: Option<Bounds>,
    /// `#[lower(value)]` of a constraint row.
    pub(crate) lower: Option<OneBound>,
    /// `#[upper(value)]` of a constraint row.
    pub(crate) upper: Option<OneBound>,
    /// `#[soft(l1 = …, l2 = …)]` of a constraint row.
    pub(crate) soft: Option<Soft>,
    pub(crate) default: Option<f64>,
    /// Whether a `#[default]` attribute was written (even one that failed to parse).
    pub(crate) default_written: bool,
    /// `#[angle]` on a state: the observer wraps its innovation to `(−π, π]`.
    pub(crate) angle: bool,
    /// Attributes that are kept on the field as written (`allow`, `cfg_attr`, …).
    pub(crate) passthrough: Vec<Attribute>,
}

/// Attributes rustc understands on a field and the macro passes through unchanged.
const PASSTHROUGH: [&str; 4] = ["allow", "expect", "warn", "deny"];

pub(crate) fn parse_field_attrs(cx: &Ctxt, role: Role, attrs: &[Attribute]) -> FieldAttrs {
    let mut out = FieldAttrs::default();
    for attr in attrs {
        let path = attr.path();
        if path.is_ident("doc") {
            if let syn::Meta::NameValue(nv) = &attr.meta {
                if let Expr::Lit(syn::ExprLit {
                    lit: Lit::Str(s), ..
                }) = &nv.value
                {
                    out.docs.push(s.value().trim().to_string());
                }
            }
            out.passthrough.push(attr.clone());
        } else if path.is_ident("bounds") {
            // Controls and constraint rows have bounds.
            let belongs = if role.is_constraints() {
                role
            } else {
                Role::Controls
            };
            let otherwise = if role == Role::States {
                "has no declared bounds: set them at run time with \
                 `Solver::set_state_bounds(stage, &lower, &upper)` (or `set_state_bounds_all`), \
                 or declare a `#[path_constraints]` row"
            } else {
                "has no bounds here"
            };
            if placed(cx, attr, role, belongs, otherwise, out.bounds.is_some()) {
                out.bounds = parse_bounds(cx, attr);
            }
        } else if path.is_ident("lower") || path.is_ident("upper") || path.is_ident("soft") {
            constraint_attr(cx, role, attr, &mut out);
        } else if path.is_ident("default") {
            let first = !out.default_written;
            if placed(cx, attr, role, Role::Params, "has no default here", !first) {
                out.default_written = true;
                out.default = parse_numbers::<1>(cx, attr, "default(value)").map(|[v]| v);
            }
        } else if path.is_ident("angle") {
            if placed(cx, attr, role, Role::States, "is not wrapped", out.angle) {
                if !matches!(attr.meta, syn::Meta::Path(_)) {
                    cx.error_spanned_by(attr, "`#[angle]` takes no arguments");
                }
                out.angle = true;
            }
        } else if PASSTHROUGH.iter().any(|p| path.is_ident(p)) {
            out.passthrough.push(attr.clone());
        } else {
            let expected = match role {
                Role::Controls => "`#[bounds(lower, upper)]` or a doc comment",
                Role::Params => "`#[default(value)]` or a doc comment",
                Role::States => "`#[angle]` or a doc comment",
                Role::PathConstraints | Role::TerminalConstraints => {
                    "`#[bounds(lower, upper)]`, `#[lower(value)]`, `#[upper(value)]`, \
                     `#[soft(l1 = …, l2 = …)]` or a doc comment"
                }
                _ => "a doc comment",
            };
            cx.error_spanned_by(
                path,
                format!(
                    "unknown attribute `{}` on a {}; expected {expected}",
                    quote::ToTokens::to_token_stream(path)
                        .to_string()
                        .replace(' ', ""),
                    role.noun()
                ),
            );
        }
    }
    out
}

/// `#[lower(v)]`, `#[upper(v)]` or `#[soft(l1 = a, l2 = b)]`, which belong on constraint rows.
fn constraint_attr(cx: &Ctxt, role: Role, attr: &Attribute, out: &mut FieldAttrs) {
    let name = quote::ToTokens::to_token_stream(attr.path()).to_string();
    if !role.is_constraints() {
        cx.error_spanned_by(
            attr,
            format!(
                "`#[{name}]` belongs on a row of a `#[path_constraints]` or \
                 `#[terminal_constraints]` struct; a {} has none",
                role.noun()
            ),
        );
        return;
    }
    let seen = match name.as_str() {
        "lower" => out.lower.is_some(),
        "upper" => out.upper.is_some(),
        _ => out.soft.is_some(),
    };
    if seen {
        cx.error_spanned_by(attr, format!("duplicate `#[{name}]` attribute"));
        return;
    }
    let span = match &attr.meta {
        syn::Meta::List(list) => syn::spanned::Spanned::span(&list.tokens),
        _ => syn::spanned::Spanned::span(attr),
    };
    match name.as_str() {
        "lower" | "upper" => {
            let form = format!("{name}(value)");
            if let Some([value]) = parse_numbers::<1>(cx, attr, &form) {
                let b = Some(OneBound { value, span });
                if name == "lower" {
                    out.lower = b;
                } else {
                    out.upper = b;
                }
            }
        }
        _ => out.soft = parse_soft(cx, attr, span),
    }
}

/// `#[soft(l1 = a, l2 = b)]`: both weights, each once, as numbers.
fn parse_soft(cx: &Ctxt, attr: &Attribute, span: Span) -> Option<Soft> {
    let form = "expected `#[soft(l1 = <number>, l2 = <number>)]`";
    let (mut l1, mut l2) = (None, None);
    let result = attr.parse_nested_meta(|meta| {
        let slot = if meta.path.is_ident("l1") {
            &mut l1
        } else if meta.path.is_ident("l2") {
            &mut l2
        } else {
            return Err(meta.error(format!("unknown slack weight; {form}")));
        };
        if slot.is_some() {
            return Err(meta.error("this weight is given twice"));
        }
        let expr: Expr = meta.value()?.parse()?;
        match number(&expr) {
            Some(v) => *slot = Some(v),
            None => {
                return Err(syn::Error::new_spanned(
                    expr,
                    format!("not a number; {form}"),
                ))
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        cx.syn_error(e);
        return None;
    }
    match (l1, l2) {
        (Some(l1), Some(l2)) => Some(Soft { l1, l2, span }),
        _ => {
            cx.error_spanned_by(attr, format!("both slack weights are needed; {form}"));
            None
        }
    }
}

/// Whether a field attribute stands where it belongs: on a field of the `belongs` struct (else
/// "`#[name]` belongs on a …; a {role's noun} {otherwise}") and for the first time (`seen`).
fn placed(
    cx: &Ctxt,
    attr: &Attribute,
    role: Role,
    belongs: Role,
    otherwise: &str,
    seen: bool,
) -> bool {
    let name = quote::ToTokens::to_token_stream(attr.path()).to_string();
    if role != belongs {
        cx.error_spanned_by(
            attr,
            format!(
                "`#[{name}]` belongs on a {}; a {} {otherwise}",
                belongs.noun(),
                role.noun()
            ),
        );
        false
    } else if seen {
        cx.error_spanned_by(attr, format!("duplicate `#[{name}]` attribute"));
        false
    } else {
        true
    }
}

fn parse_bounds(cx: &Ctxt, attr: &Attribute) -> Option<Bounds> {
    let [lower, upper] = parse_numbers::<2>(cx, attr, "bounds(lower, upper)")?;
    Some(Bounds {
        lower,
        upper,
        span: match &attr.meta {
            syn::Meta::List(list) => syn::spanned::Spanned::span(&list.tokens),
            _ => syn::spanned::Spanned::span(attr),
        },
    })
}

/// Exactly `K` numeric literals (optionally negated) as the attribute's arguments.
fn parse_numbers<const K: usize>(cx: &Ctxt, attr: &Attribute, form: &str) -> Option<[f64; K]> {
    let args = match attr.parse_args_with(Punctuated::<Expr, Token![,]>::parse_terminated) {
        Ok(args) => args,
        Err(e) => {
            cx.syn_error(syn::Error::new(
                e.span(),
                format!("expected `#[{form}]`: {e}"),
            ));
            return None;
        }
    };
    if args.len() != K {
        cx.error_spanned_by(
            attr,
            format!(
                "expected `#[{form}]` with {K} number(s), found {}",
                args.len()
            ),
        );
        return None;
    }
    let mut out = [0.0; K];
    let mut ok = true;
    for (slot, expr) in out.iter_mut().zip(args.iter()) {
        match number(expr) {
            Some(v) => *slot = v,
            None => {
                cx.error_spanned_by(expr, format!("expected a number in `#[{form}]`"));
                ok = false;
            }
        }
    }
    ok.then_some(out)
}

/// The value of `1.5`, `-40`, `-(2.0)`, `inf`, `-inf` (or `f64::INFINITY`); `None` for anything
/// else.
fn number(expr: &Expr) -> Option<f64> {
    match expr {
        Expr::Path(p)
            if p.qself.is_none()
                && (p.path.is_ident("inf")
                    || quote::ToTokens::to_token_stream(&p.path).to_string()
                        == "f64 :: INFINITY") =>
        {
            Some(f64::INFINITY)
        }
        Expr::Lit(lit) => match &lit.lit {
            Lit::Float(f) => f.base10_parse().ok(),
            Lit::Int(i) => i.base10_parse::<i64>().ok().map(|v| v as f64),
            _ => None,
        },
        Expr::Unary(u) if matches!(u.op, UnOp::Neg(_)) => number(&u.expr).map(|v| -v),
        Expr::Paren(p) => number(&p.expr),
        Expr::Group(g) => number(&g.expr),
        _ => None,
    }
}
