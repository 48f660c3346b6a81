//! Stage 2: the rules a model must satisfy, one small function per rule. Each violation is
//! reported at the offending token; all of them are collected before the macro gives up.

use std::collections::HashMap;

use syn::{FnArg, GenericArgument, Ident, ItemFn, PathArguments, ReturnType, Type};

use crate::attr::Role;
use crate::ctxt::Ctxt;
use crate::parse::{Model, VarStruct};

pub(crate) fn check(cx: &Ctxt, model: &Model) {
    required_structs(cx, model);
    unique_markers(cx, model);
    for var in &model.vars {
        struct_shape(cx, var);
    }
    param_defaults(cx, model);
    control_bounds(cx, model);
    unique_names(cx, model);
    dynamics_signature(cx, model);
    output_signature(cx, model);
    terminal_output_signature(cx, model);
    constraint_rows(cx, model);
    constraint_signatures(cx, model);
}

/// States, controls and parameter slots must be declared.
fn required_structs(cx: &Ctxt, model: &Model) {
    for role in [Role::States, Role::Controls, Role::Params] {
        if model.var(role).is_none() {
            cx.error_spanned_by(
                &model.module.ident,
                format!(
                    "model `{}` declares no `#[{}]` struct",
                    model.module.ident,
                    role.marker()
                ),
            );
        }
    }
}

/// Each marker is used at most once.
fn unique_markers(cx: &Ctxt, model: &Model) {
    for (i, var) in model.vars.iter().enumerate() {
        if let Some(first) = model.vars[..i].iter().find(|v| v.role == var.role) {
            cx.error_spanned_by(
                &var.marker,
                format!(
                    "a second `#[{}]` struct; `{}` is already the model's {}",
                    var.role.marker(),
                    first.ident,
                    var.role.marker()
                ),
            );
        }
    }
}

/// A marked struct has named fields, one type parameter (the scalar) and every field of that type.
fn struct_shape(cx: &Ctxt, var: &VarStruct) {
    if let Some(tokens) = &var.not_named {
        cx.error_spanned_by(
            tokens,
            format!(
                "a `#[{}]` struct needs named fields: `struct {}<S> {{ pub a: S, … }}`",
                var.role.marker(),
                var.ident
            ),
        );
        return;
    }
    let Some(scalar) = var.scalar_param() else {
        cx.error_spanned_by(
            if var.generics.params.is_empty() {
                quote::ToTokens::to_token_stream(&var.ident)
            } else {
                quote::ToTokens::to_token_stream(&var.generics)
            },
            format!(
                "`{}` must have exactly one type parameter, the scalar: `struct {}<S>`",
                var.ident, var.ident
            ),
        );
        return;
    };
    if var.fields.is_empty() {
        cx.error_spanned_by(
            &var.ident,
            format!(
                "`{}` has no fields; a {} struct needs at least one",
                var.ident,
                var.role.marker()
            ),
        );
    }
    for field in &var.fields {
        if !is_ident_type(&field.ty, scalar) {
            cx.error_spanned_by(
                &field.ty,
                format!(
                    "every {} is a scalar: write `{}: {}`",
                    var.role.noun(),
                    field.ident,
                    scalar
                ),
            );
        }
    }
}

/// Every parameter slot has a default value.
fn param_defaults(cx: &Ctxt, model: &Model) {
    let Some(params) = model.var(Role::Params) else {
        return;
    };
    for field in &params.fields {
        if !field.attrs.default_written {
            cx.error_spanned_by(
                &field.ident,
                format!(
                    "parameter slot `{}` needs a default: `#[default(value)]`",
                    field.ident
                ),
            );
        }
    }
}

/// Control bounds satisfy `lower <= upper`.
fn control_bounds(cx: &Ctxt, model: &Model) {
    let Some(controls) = model.var(Role::Controls) else {
        return;
    };
    for field in &controls.fields {
        if let Some(b) = field.attrs.bounds {
            if !(b.lower <= b.upper) {
                cx.syn_error(syn::Error::new(
                    b.span,
                    format!(
                        "lower bound {} of control `{}` is greater than its upper bound {}",
                        b.lower, field.ident, b.upper
                    ),
                ));
            }
        }
    }
}

/// Names of states, controls and parameter slots are unique (they name columns in logs).
fn unique_names(cx: &Ctxt, model: &Model) {
    let mut seen: HashMap<String, Role> = HashMap::new();
    for role in [Role::States, Role::Controls, Role::Params] {
        let Some(var) = model.var(role) else { continue };
        for field in &var.fields {
            let name = field.ident.to_string();
            if let Some(first) = seen.get(&name) {
                cx.error_spanned_by(
                    &field.ident,
                    format!(
                        "duplicated name `{name}`: already a {}; names of states, controls and \
                         parameter slots must be unique",
                        first.noun()
                    ),
                );
            } else {
                seen.insert(name, role);
            }
        }
    }
}

/// `fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S>`.
fn dynamics_signature(cx: &Ctxt, model: &Model) {
    let Some(f) = &model.dynamics else {
        cx.error_spanned_by(
            &model.module.ident,
            format!(
                "model `{}` has no `dynamics` function; expected \
                 `pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S>`",
                model.module.ident
            ),
        );
        return;
    };
    let roles = [Role::States, Role::Controls, Role::Params];
    signature(cx, model, f, &roles, &[Role::States]);
}

/// `fn output(x, u, p) -> Output<S>`, present exactly when an `#[output]` struct is.
fn output_signature(cx: &Ctxt, model: &Model) {
    match (&model.output, model.var(Role::Output)) {
        (Some(f), _) => signature(
            cx,
            model,
            f,
            &[Role::States, Role::Controls, Role::Params],
            &[Role::Output],
        ),
        (None, Some(var)) => cx.error_spanned_by(
            &var.ident,
            format!(
                "`#[output]` struct `{}` but no `output` function; expected \
                 `pub fn output<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> {}<S>`",
                var.ident, var.ident
            ),
        ),
        (None, None) => {}
    }
}

/// `fn terminal_output(x, p) -> State<S> | Output<S> | TerminalOutput<S>`.
fn terminal_output_signature(cx: &Ctxt, model: &Model) {
    match (&model.terminal_output, model.var(Role::TerminalOutput)) {
        (Some(f), _) => signature(
            cx,
            model,
            f,
            &[Role::States, Role::Params],
            &[Role::States, Role::Output, Role::TerminalOutput],
        ),
        (None, Some(var)) => cx.error_spanned_by(
            &var.ident,
            format!(
                "`#[terminal_output]` struct `{}` but no `terminal_output` function",
                var.ident
            ),
        ),
        (None, None) => {}
    }
}

/// A model function: one type parameter, `&Struct<S>` arguments of the given roles in order and a
/// return type of one of the allowed roles.
fn signature(cx: &Ctxt, model: &Model, f: &ItemFn, args: &[Role], returns: &[Role]) {
    let name = &f.sig.ident;
    let expected_args: Vec<String> = args
        .iter()
        .map(|r| match model.var(*r) {
            Some(v) => format!("&{}<S>", v.ident),
            None => format!("&<#[{}] struct><S>", r.marker()),
        })
        .collect();
    let generics = &f.sig.generics;
    let scalar = {
        let mut types = generics.type_params();
        match (types.next(), types.next()) {
            (Some(t), None) if generics.params.len() == 1 => Some(t.ident.clone()),
            _ => None,
        }
    };
    let Some(scalar) = scalar else {
        cx.error_spanned_by(
            if generics.params.is_empty() {
                quote::ToTokens::to_token_stream(name)
            } else {
                quote::ToTokens::to_token_stream(generics)
            },
            format!(
                "`{name}` must be generic over exactly one scalar type: `fn {name}<S: Scalar>(…)`"
            ),
        );
        return;
    };
    if f.sig.inputs.len() != args.len() {
        cx.error_spanned_by(
            &f.sig.inputs,
            format!(
                "`{name}` takes {} arguments: ({}), found {}",
                args.len(),
                expected_args.join(", "),
                f.sig.inputs.len()
            ),
        );
    } else {
        for ((arg, role), expected) in f.sig.inputs.iter().zip(args).zip(&expected_args) {
            let ok = match arg {
                FnArg::Typed(pt) => match &*pt.ty {
                    Type::Reference(r) if r.mutability.is_none() => struct_of(&r.elem, &scalar)
                        .is_some_and(|id| model.var(*role).is_some_and(|v| &v.ident == id)),
                    _ => false,
                },
                FnArg::Receiver(_) => false,
            };
            if !ok {
                let at = match arg {
                    FnArg::Typed(pt) => quote::ToTokens::to_token_stream(&pt.ty),
                    other => quote::ToTokens::to_token_stream(other),
                };
                cx.error_spanned_by(
                    at,
                    format!("wrong argument type in `{name}`: expected `{expected}`"),
                );
            }
        }
    }
    let expected_ret: Vec<String> = returns
        .iter()
        .filter_map(|r| model.var(*r).map(|v| format!("{}<S>", v.ident)))
        .collect();
    match &f.sig.output {
        ReturnType::Default => cx.error_spanned_by(
            &f.sig,
            format!("`{name}` must return {}", expected_ret.join(" or ")),
        ),
        ReturnType::Type(_, ty) => {
            let ok = struct_of(ty, &scalar)
                .and_then(|id| model.var_named(id))
                .is_some_and(|v| returns.contains(&v.role));
            if !ok {
                cx.error_spanned_by(
                    ty,
                    format!(
                        "wrong return type of `{name}`: expected {}",
                        expected_ret.join(" or ")
                    ),
                );
            }
        }
    }
}

/// `Name<S>` → `Name`.
fn struct_of<'a>(ty: &'a Type, scalar: &Ident) -> Option<&'a Ident> {
    let Type::Path(tp) = ty else { return None };
    if tp.qself.is_some() || tp.path.segments.len() != 1 {
        return None;
    }
    let seg = &tp.path.segments[0];
    let PathArguments::AngleBracketed(args) = &seg.arguments else {
        return None;
    };
    match args.args.first() {
        Some(GenericArgument::Type(t)) if args.args.len() == 1 && is_ident_type(t, scalar) => {
            Some(&seg.ident)
        }
        _ => None,
    }
}

fn is_ident_type(ty: &Type, ident: &Ident) -> bool {
    matches!(ty, Type::Path(tp) if tp.qself.is_none() && tp.path.is_ident(ident))
}

/// Every constraint row has a bound (`#[bounds]`, or `#[lower]` and/or `#[upper]`, not both
/// forms), its bounds in order, and non-negative finite slack weights.
fn constraint_rows(cx: &Ctxt, model: &Model) {
    for var in model.vars.iter().filter(|v| v.role.is_constraints()) {
        for field in &var.fields {
            let a = &field.attrs;
            let name = &field.ident;
            if let (Some(_), Some(one)) = (a.bounds, a.lower.or(a.upper)) {
                cx.syn_error(syn::Error::new(
                    one.span,
                    format!(
                        "constraint `{name}` has `#[bounds]` already; write either \
                         `#[bounds(lower, upper)]` or `#[lower]`/`#[upper]`"
                    ),
                ));
                continue;
            }
            let (lower, upper, span) = match (a.bounds, a.lower, a.upper) {
                (Some(b), _, _) => (b.lower, b.upper, b.span),
                (None, None, None) => {
                    cx.error_spanned_by(
                        name,
                        format!(
                            "constraint `{name}` has no bound: write `#[bounds(lower, upper)]`, \
                             `#[lower(value)]` or `#[upper(value)]` (or `#[bounds(-inf, inf)]` \
                             for a row imposed only once its bounds are set at run time)"
                        ),
                    );
                    continue;
                }
                (None, l, u) => (
                    l.map_or(f64::NEG_INFINITY, |b| b.value),
                    u.map_or(f64::INFINITY, |b| b.value),
                    u.or(l)
                        .map_or_else(proc_macro2::Span::call_site, |b| b.span),
                ),
            };
            if !(lower <= upper) {
                cx.syn_error(syn::Error::new(
                    span,
                    format!(
                        "lower bound {lower} of constraint `{name}` is greater than its upper \
                         bound {upper}"
                    ),
                ));
            }
            if let Some(soft) = a.soft {
                if !(soft.l1 >= 0.0 && soft.l2 >= 0.0 && soft.l1.is_finite() && soft.l2.is_finite())
                {
                    cx.syn_error(syn::Error::new(
                        soft.span,
                        format!(
                            "the slack weights of constraint `{name}` must be finite and not \
                             negative"
                        ),
                    ));
                }
            }
        }
    }
}

/// `fn path_constraints(x, u, p) -> PathConstraints<S>` and
/// `fn terminal_constraints(x, p) -> TerminalConstraints<S>`, each present exactly when its
/// struct is.
fn constraint_signatures(cx: &Ctxt, model: &Model) {
    for (role, f, args) in [
        (
            Role::PathConstraints,
            &model.path_constraints,
            &[Role::States, Role::Controls, Role::Params][..],
        ),
        (
            Role::TerminalConstraints,
            &model.terminal_constraints,
            &[Role::States, Role::Params][..],
        ),
    ] {
        match (f, model.var(role)) {
            (Some(f), Some(_)) => signature(cx, model, f, args, &[role]),
            (Some(f), None) => cx.error_spanned_by(
                &f.sig.ident,
                format!(
                    "`{}` but no `#[{}]` struct to name its rows",
                    role.marker(),
                    role.marker()
                ),
            ),
            (None, Some(var)) => cx.error_spanned_by(
                &var.ident,
                format!(
                    "`#[{}]` struct `{}` but no `{}` function",
                    role.marker(),
                    var.ident,
                    role.marker()
                ),
            ),
            (None, None) => {}
        }
    }
}
