//! Stage 3: code generation (`quote!` only). The output is the user's module, with the marked
//! structs given derives and conversions, plus the model-specific glue: dimension constants, names,
//! bounds, defaults and a zero-sized `Model` type implementing the runtime's traits. RK4, the
//! Jacobians and the solvers are generic runtime code instantiated with these sizes.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use syn::{Ident, Item};

use crate::attr::Role;
use crate::parse::{Model, VarStruct};

/// What every generated item needs: the runtime's path and the three required structs.
struct Ctx<'a> {
    /// `::oc` or the path of `crate = "…"`.
    rt: TokenStream,
    model: &'a Model,
    states: &'a VarStruct,
    controls: &'a VarStruct,
    params: &'a VarStruct,
}

/// A least-squares output (stage or terminal): its size, names, the body of the trait method,
/// and whether it is the identity (`y = [x; u]`, `y_N = x`).
struct Output {
    n: usize,
    names: Vec<String>,
    body: TokenStream,
    identity: bool,
}

pub(crate) fn generate(model: &Model) -> TokenStream {
    // `check` has guaranteed these three exist.
    let (Some(states), Some(controls), Some(params)) = (
        model.var(Role::States),
        model.var(Role::Controls),
        model.var(Role::Params),
    ) else {
        unreachable!("checked: states, controls and params are declared")
    };
    let krate = &model.args.krate;
    let cx = Ctx {
        rt: quote!(#krate),
        model,
        states,
        controls,
        params,
    };
    let module = &model.module;
    let (attrs, vis, ident) = (&module.attrs, &module.vis, &module.ident);
    let module_doc = crate::docs::module_doc(model);
    let (items, literal_wrapper) = user_items(&cx);
    let (stage, terminal) = (stage_output(&cx), terminal_output(&cx));
    let dimensions = dimensions(&cx, &stage, &terminal);
    let conversions = model.vars.iter().map(|v| conversions(&cx.rt, v));
    let slot_defaults = slot_defaults(&cx);
    let control_bounds = control_bounds(&cx);
    let dynamics = dynamics_impl(&cx);
    let least_squares = least_squares_impl(&cx, &stage, &terminal);
    let constraints = constraints_impl(&cx);
    let aliases = aliases(&cx.rt);
    let methods = model_methods(&cx);
    quote! {
        #module_doc
        #(#attrs)*
        #vis mod #ident {
            #(#items)*
            #literal_wrapper

            #dimensions

            #(#conversions)*

            #slot_defaults

            #control_bounds

            /// The model as a type: the runtime's integrators, Jacobians and solvers are generic
            /// over it.
            #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
            pub struct Model;

            #dynamics

            #least_squares

            #constraints

            #aliases

            #methods
        }
    }
}

/// The user's items (documented where the user did not, `crate::docs`), the marked structs with
/// their derives, and the wrapper of float literals on the left of an operator if any was
/// rewritten (`crate::literals`).
fn user_items(cx: &Ctx) -> (Vec<TokenStream>, Option<TokenStream>) {
    let model = cx.model;
    let mut items = crate::docs::documented_items(model);
    let literal_wrapper =
        crate::literals::rewrite(&mut items).then(|| crate::literals::wrapper(&cx.rt));
    let items = items
        .iter()
        .map(|item| match item {
            // Field names are the model's variable names, in the case the user writes them
            // (`X`, `N`).
            Item::Struct(s) if model.var_named(&s.ident).is_some() => {
                quote!(#[derive(Clone, Copy, Debug, PartialEq)] #[allow(non_snake_case)] #s)
            }
            other => quote!(#other),
        })
        .collect();
    (items, literal_wrapper)
}

/// The stage output: the user's `output`, or `y = [x; u]`.
fn stage_output(cx: &Ctx) -> Output {
    let (state_t, control_t, params_t) = (&cx.states.ident, &cx.controls.ident, &cx.params.ident);
    match (&cx.model.output, cx.model.var(Role::Output)) {
        (Some(_), Some(out)) => Output {
            n: out.fields.len(),
            names: names(out),
            body: quote!(output(&#state_t::from_array(*x), &#control_t::from_array(*u), &#params_t::from_array(*p)).to_array()),
            identity: false,
        },
        _ => {
            let mut all = names(cx.states);
            all.extend(names(cx.controls));
            Output {
                n: cx.states.fields.len() + cx.controls.fields.len(),
                names: all,
                body: quote!({
                    let _ = p;
                    ::core::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] })
                }),
                identity: true,
            }
        }
    }
}

/// The terminal output: the user's `terminal_output`, or `y_N = x`.
fn terminal_output(cx: &Ctx) -> Output {
    let model = cx.model;
    let (state_t, params_t) = (&cx.states.ident, &cx.params.ident);
    let terminal_var = model
        .terminal_output
        .as_ref()
        .and_then(|f| match &f.sig.output {
            syn::ReturnType::Type(_, ty) => match &**ty {
                syn::Type::Path(tp) => tp
                    .path
                    .segments
                    .last()
                    .and_then(|s| model.var_named(&s.ident)),
                _ => None,
            },
            syn::ReturnType::Default => None,
        });
    match terminal_var {
        Some(var) => Output {
            n: var.fields.len(),
            names: names(var),
            body: quote!(terminal_output(&#state_t::from_array(*x), &#params_t::from_array(*p)).to_array()),
            identity: false,
        },
        None => Output {
            n: cx.states.fields.len(),
            names: names(cx.states),
            body: quote!({
                let _ = p;
                *x
            }),
            identity: true,
        },
    }
}

/// The dimension constants and the output names.
fn dimensions(cx: &Ctx, stage: &Output, terminal: &Output) -> TokenStream {
    let [nx, nu, np, ny, nyn] = [
        cx.states.fields.len(),
        cx.controls.fields.len(),
        cx.params.fields.len(),
        stage.n,
        terminal.n,
    ]
    .map(Literal::usize_unsuffixed);
    let (output_names, terminal_names) = (&stage.names, &terminal.names);
    quote! {
        /// Number of states.
        pub const NX: usize = #nx;
        /// Number of controls.
        pub const NU: usize = #nu;
        /// Number of parameter slots.
        pub const NP: usize = #np;
        /// Number of stage outputs of the least-squares cost.
        pub const NY: usize = #ny;
        /// Number of terminal outputs of the least-squares cost.
        pub const NYN: usize = #nyn;
        /// Names of the stage outputs, in vector order.
        pub const OUTPUT_NAMES: [&str; NY] = [#(#output_names),*];
        /// Names of the terminal outputs, in vector order.
        pub const TERMINAL_OUTPUT_NAMES: [&str; NYN] = [#(#terminal_names),*];
    }
}

/// The default of every slot (`#[default]`, else 0).
fn defaults(params: &VarStruct) -> Vec<TokenStream> {
    params
        .fields
        .iter()
        .map(|f| number(f.attrs.default.unwrap_or(0.0)))
        .collect()
}

/// The lower or upper bound of every control (`#[bounds]`, else ∓inf).
fn control_bound(controls: &VarStruct, upper: bool) -> Vec<TokenStream> {
    controls
        .fields
        .iter()
        .map(|f| {
            number(match (f.attrs.bounds, upper) {
                (Some(b), false) => b.lower,
                (Some(b), true) => b.upper,
                (None, false) => f64::NEG_INFINITY,
                (None, true) => f64::INFINITY,
            })
        })
        .collect()
}

/// `Params::DEFAULTS`, `Params::DOCS` and `Default for Params<f64>`.
fn slot_defaults(cx: &Ctx) -> TokenStream {
    let params_t = &cx.params.ident;
    let param_fields = cx.params.fields.iter().map(|f| &f.ident);
    let param_docs = cx.params.fields.iter().map(|f| f.attrs.docs.join(" "));
    let defaults = defaults(cx.params);
    quote! {
        #[automatically_derived]
        impl #params_t<f64> {
            /// The default value of every slot (`#[default]`).
            pub const DEFAULTS: Self = Self { #(#param_fields: #defaults),* };
            /// The doc comment of every slot, in vector order.
            pub const DOCS: [&str; NP] = [#(#param_docs),*];
        }

        #[automatically_derived]
        impl ::core::default::Default for #params_t<f64> {
            fn default() -> Self {
                Self::DEFAULTS
            }
        }
    }
}

/// `Control::LOWER` and `Control::UPPER`.
fn control_bounds(cx: &Ctx) -> TokenStream {
    let control_t = &cx.controls.ident;
    let control_fields: Vec<&Ident> = cx.controls.fields.iter().map(|f| &f.ident).collect();
    let (lower, upper) = (
        control_bound(cx.controls, false),
        control_bound(cx.controls, true),
    );
    quote! {
        #[automatically_derived]
        impl #control_t<f64> {
            /// Lower bounds (`#[bounds]`; `-inf` where none is given).
            pub const LOWER: Self = Self { #(#control_fields: #lower),* };
            /// Upper bounds (`#[bounds]`; `+inf` where none is given).
            pub const UPPER: Self = Self { #(#control_fields: #upper),* };
        }
    }
}

/// `impl Dynamics for Model`: names, bounds, defaults, substeps, angle states and the
/// right-hand side (the user's `dynamics`).
fn dynamics_impl(cx: &Ctx) -> TokenStream {
    let rt = &cx.rt;
    let name = cx.model.module.ident.to_string();
    let (state_t, control_t, params_t) = (&cx.states.ident, &cx.controls.ident, &cx.params.ident);
    let (state_names, control_names, param_names) =
        (names(cx.states), names(cx.controls), names(cx.params));
    let defaults = defaults(cx.params);
    let (lower, upper) = (
        control_bound(cx.controls, false),
        control_bound(cx.controls, true),
    );
    let substeps = Literal::usize_unsuffixed(cx.model.args.substeps);
    let angles = cx.states.fields.iter().map(|f| f.attrs.angle);
    quote! {
        #[automatically_derived]
        impl #rt::model::Dynamics<NX, NU, NP> for Model {
            const NAME: &'static str = #name;
            const STATE_NAMES: [&'static str; NX] = [#(#state_names),*];
            const CONTROL_NAMES: [&'static str; NU] = [#(#control_names),*];
            const PARAM_NAMES: [&'static str; NP] = [#(#param_names),*];
            const PARAM_DOCS: [&'static str; NP] = #params_t::<f64>::DOCS;
            const PARAM_DEFAULTS: [f64; NP] = [#(#defaults),*];
            const CONTROL_LOWER: [f64; NU] = [#(#lower),*];
            const CONTROL_UPPER: [f64; NU] = [#(#upper),*];
            const SUBSTEPS: usize = #substeps;
            const ANGLE_STATES: [bool; NX] = [#(#angles),*];

            #[inline(always)]
            fn rhs<S: #rt::Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NX] {
                dynamics(&#state_t::from_array(*x), &#control_t::from_array(*u), &#params_t::from_array(*p)).to_array()
            }
        }
    }
}

/// `impl LeastSquares for Model`: the stage and terminal outputs of the cost.
fn least_squares_impl(cx: &Ctx, stage: &Output, terminal: &Output) -> TokenStream {
    let rt = &cx.rt;
    let (output_body, terminal_body) = (&stage.body, &terminal.body);
    let (identity_output, identity_terminal) = (stage.identity, terminal.identity);
    quote! {
        #[automatically_derived]
        impl #rt::model::LeastSquares<NX, NU, NP, NY, NYN> for Model {
            const OUTPUT_NAMES: [&'static str; NY] = OUTPUT_NAMES;
            const TERMINAL_OUTPUT_NAMES: [&'static str; NYN] = TERMINAL_OUTPUT_NAMES;
            const IDENTITY_OUTPUT: bool = #identity_output;
            const IDENTITY_TERMINAL_OUTPUT: bool = #identity_terminal;

            #[inline(always)]
            fn output<S: #rt::Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NY] {
                #output_body
            }

            #[inline(always)]
            fn terminal_output<S: #rt::Scalar>(x: &[S; NX], p: &[S; NP]) -> [S; NYN] {
                #terminal_body
            }
        }
    }
}

/// `impl Constraints for Model`: the declared rows with their default bounds and softness, and
/// the functions that hand the rows of the user's struct to the runtime (empty without
/// `#[path_constraints]` / `#[terminal_constraints]`).
fn constraints_impl(cx: &Ctx) -> TokenStream {
    let rt = &cx.rt;
    let (state_t, control_t, params_t) = (&cx.states.ident, &cx.controls.ident, &cx.params.ident);
    let declared = |var: &VarStruct| {
        let rows = var.fields.iter().map(|f| {
            let a = &f.attrs;
            let (lower, upper) = match a.bounds {
                Some(b) => (b.lower, b.upper),
                None => (
                    a.lower.map_or(f64::NEG_INFINITY, |b| b.value),
                    a.upper.map_or(f64::INFINITY, |b| b.value),
                ),
            };
            let (name, lower, upper) = (f.ident.to_string(), number(lower), number(upper));
            let soft = match a.soft {
                Some(s) => {
                    let (l1, l2) = (number(s.l1), number(s.l2));
                    quote!(::core::option::Option::Some([#l1, #l2]))
                }
                None => quote!(::core::option::Option::None),
            };
            quote! {
                #rt::model::DeclaredConstraint { name: #name, lower: #lower, upper: #upper, soft: #soft }
            }
        });
        rows.collect::<Vec<_>>()
    };
    let mut items = Vec::new();
    let mut path_rows = Vec::new();
    if let (Some(var), Some(f)) = (
        cx.model.var(Role::PathConstraints),
        &cx.model.path_constraints,
    ) {
        let rows = declared(var);
        let state_rows = if ignores_argument(f, 1) {
            Literal::usize_unsuffixed(rows.len())
        } else {
            Literal::usize_unsuffixed(0)
        };
        path_rows.clone_from(&rows);
        items.push(quote! {
            const PATH_CONSTRAINTS: &'static [#rt::model::DeclaredConstraint] = &[#(#rows),*];
            const STATE_PATH_ROWS: usize = #state_rows;

            #[inline(always)]
            fn path_constraints<S: #rt::Scalar>(
                x: &[S; NX], u: &[S; NU], p: &[S; NP], out: &mut impl FnMut(usize, S),
            ) {
                let h = path_constraints(&#state_t::from_array(*x), &#control_t::from_array(*u), &#params_t::from_array(*p));
                for (i, v) in h.to_array().into_iter().enumerate() {
                    out(i, v);
                }
            }
        });
    }
    if let (Some(var), Some(_)) = (
        cx.model.var(Role::TerminalConstraints),
        &cx.model.terminal_constraints,
    ) {
        let rows = declared(var);
        items.push(quote! {
            const TERMINAL_CONSTRAINTS: &'static [#rt::model::DeclaredConstraint] = &[#(#rows),*];

            #[inline(always)]
            fn terminal_constraints<S: #rt::Scalar>(
                x: &[S; NX], p: &[S; NP], out: &mut impl FnMut(usize, S),
            ) {
                let h = terminal_constraints(&#state_t::from_array(*x), &#params_t::from_array(*p));
                for (i, v) in h.to_array().into_iter().enumerate() {
                    out(i, v);
                }
            }
        });
    }
    let controls = cx.controls.fields.iter().map(|f| f.ident.to_string());
    let previous = controls.clone().map(|c| format!("{c}_prev"));
    let rates: Vec<String> = controls.map(|c| format!("{c}_rate")).collect();
    let rate_rows = rates.iter().map(|name| {
        quote! {
            #rt::model::DeclaredConstraint {
                name: #name, lower: f64::NEG_INFINITY, upper: f64::INFINITY, soft: ::core::option::Option::None,
            }
        }
    });
    quote! {
        #[automatically_derived]
        impl #rt::model::Constraints<NX, NU, NP> for Model {
            #(#items)*
        }

        #[automatically_derived]
        impl #rt::input_rates::InputRateDeclarations<NU> for Model {
            const PREVIOUS_CONTROL_NAMES: [&'static str; NU] = [#(#previous),*];
            const RATE_NAMES: [&'static str; NU] = [#(#rates),*];
            const PATH_CONSTRAINTS_WITH_RATES: &'static [#rt::model::DeclaredConstraint] =
                &[#(#path_rows,)* #(#rate_rows),*];
        }
    }
}

/// Whether argument `i` of `f` is `_` or named `_…` (unused by the user's own account).
fn ignores_argument(f: &syn::ItemFn, i: usize) -> bool {
    match f.sig.inputs.iter().nth(i) {
        Some(syn::FnArg::Typed(pt)) => match &*pt.pat {
            syn::Pat::Wild(_) => true,
            syn::Pat::Ident(id) => id.ident.to_string().starts_with('_'),
            _ => false,
        },
        _ => false,
    }
}

/// The `Solver` and `Linearisation` aliases.
fn aliases(rt: &TokenStream) -> TokenStream {
    quote! {
        /// The multiple-shooting SQP / SQP-RTI solver of this model:
        /// `Solver::new(oc::sqp::SolverConfig::new(horizon, dt))`.
        pub type Solver = #rt::sqp::Solver<Model, NX, NU, NP, NY, NYN>;

        /// The RK4 map of this model linearised at a point.
        pub type Linearisation = #rt::integrator::Linearisation<NX, NU>;

        /// Number of states with the input applied last (`[x; u_prev]`).
        pub const NX_RATES: usize = NX + NU;
        /// Number of stage outputs with the input rates (`[y; u − u_prev]`).
        pub const NY_RATES: usize = NY + NU;

        /// This model with input-rate limits and costs (`oc::input_rates`): the input applied
        /// last as states, the rates as path rows and stage outputs.
        pub type RateModel = #rt::input_rates::WithInputRates<Model, NX, NY>;

        /// The solver of [`RateModel`]: `RateSolver::new(oc::sqp::SolverConfig::new(horizon, dt))`.
        pub type RateSolver = #rt::sqp::Solver<RateModel, NX_RATES, NU, NP, NY_RATES, NYN>;

        /// [`RateModel`] with its sizes under the names a model module has (`Model`, `NX`, …),
        /// for what takes a model module by path: `oc::c_api!(name_rates, path::to::model::rates)`.
        pub mod rates {
            /// The model with input rates.
            pub type Model = super::RateModel;
            /// Number of states (`[x; u_prev]`).
            pub const NX: usize = super::NX_RATES;
            /// Number of controls.
            pub const NU: usize = super::NU;
            /// Number of parameter slots.
            pub const NP: usize = super::NP;
            /// Number of stage outputs (`[y; u − u_prev]`).
            pub const NY: usize = super::NY_RATES;
            /// Number of terminal outputs.
            pub const NYN: usize = super::NYN;
        }
    }
}

/// `Model::rk4` and `Model::linearise` on the named structs.
fn model_methods(cx: &Ctx) -> TokenStream {
    let rt = &cx.rt;
    let (state_t, control_t, params_t) = (&cx.states.ident, &cx.controls.ident, &cx.params.ident);
    quote! {
        #[automatically_derived]
        impl Model {
            /// One RK4 interval of length `dt` (with the model's default substeps).
            pub fn rk4(x: &#state_t<f64>, u: &#control_t<f64>, p: &#params_t<f64>, dt: f64) -> #state_t<f64> {
                #state_t::from_array(#rt::integrator::rk4::<Model, f64, NX, NU, NP>(
                    &x.to_array(), &u.to_array(), &p.to_array(), dt, <Model as #rt::model::Dynamics<NX, NU, NP>>::SUBSTEPS,
                ))
            }

            /// The RK4 map and its exact Jacobians `A = ∂F/∂x`, `B = ∂F/∂u` at a point.
            pub fn linearise(x: &#state_t<f64>, u: &#control_t<f64>, p: &#params_t<f64>, dt: f64) -> Linearisation {
                let mut out = Linearisation::default();
                #rt::integrator::rk4_linearise::<Model, NX, NU, NP>(
                    &x.to_vector(), &u.to_vector(), &p.to_vector(), dt,
                    <Model as #rt::model::Dynamics<NX, NU, NP>>::SUBSTEPS, &mut out,
                );
                out
            }
        }
    }
}

/// Names, array and vector conversions of a marked struct.
fn conversions(rt: &TokenStream, var: &VarStruct) -> TokenStream {
    let t = &var.ident;
    let n = Literal::usize_unsuffixed(var.fields.len());
    let fields: Vec<&Ident> = var.fields.iter().map(|f| &f.ident).collect();
    let indices = (0..var.fields.len()).map(Literal::usize_unsuffixed);
    let names = names(var);
    let s = format_ident!("S");
    quote! {
        #[automatically_derived]
        impl<#s: ::core::marker::Copy> #t<#s> {
            /// Field names, in vector order.
            pub const NAMES: [&'static str; #n] = [#(#names),*];

            /// From an array in vector order.
            #[inline(always)]
            pub fn from_array(a: [#s; #n]) -> Self {
                // Indexing, not `let [pos, vel] = a`: no binding named after a field (`X` would
                // be `non_snake_case`, `G` the module's constant `G` as a pattern).
                Self { #(#fields: a[#indices]),* }
            }

            /// To an array in vector order.
            #[inline(always)]
            pub fn to_array(&self) -> [#s; #n] {
                [#(self.#fields),*]
            }
        }

        #[automatically_derived]
        impl #t<f64> {
            /// From a fixed-size vector in vector order.
            #[inline(always)]
            pub fn from_vector(v: &#rt::nalgebra::SVector<f64, #n>) -> Self {
                Self::from_array(#rt::integrator::to_array(v))
            }

            /// To a fixed-size vector in vector order.
            #[inline(always)]
            pub fn to_vector(&self) -> #rt::nalgebra::SVector<f64, #n> {
                #rt::integrator::to_vector(&self.to_array())
            }
        }
    }
}

fn names(var: &VarStruct) -> Vec<String> {
    var.fields.iter().map(|f| f.ident.to_string()).collect()
}

/// An `f64` as tokens: `-5.5` as `-5.5`, infinities as `f64::INFINITY`.
fn number(v: f64) -> TokenStream {
    if v.is_infinite() {
        if v > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        }
    } else {
        let abs = Literal::f64_unsuffixed(v.abs());
        if v.is_sign_negative() && v != 0.0 {
            quote!(-#abs)
        } else {
            quote!(#abs)
        }
    }
}
