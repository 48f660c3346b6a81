//! Stage 3: code generation (`quote!` only). The output is the user's module, with the marked
//! structs given derives and conversions, plus the model-specific glue: dimension constants, names,
//! bounds, defaults and a zero-sized `Model` type implementing the runtime's traits. RK4, the
//! Jacobians and the solvers are generic runtime code instantiated with these sizes.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use syn::{Ident, Item};

use crate::attr::Role;
use crate::parse::{Model, VarStruct};

pub(crate) fn generate(model: &Model) -> TokenStream {
    // `::oc` or the path of `crate = "…"`.
    let krate = &model.args.krate;
    let rt = quote!(#krate);
    let module = &model.module;
    let (attrs, vis, ident) = (&module.attrs, &module.vis, &module.ident);
    let name = ident.to_string();
    // `check` has guaranteed these three exist.
    let (Some(states), Some(controls), Some(params)) = (
        model.var(Role::States),
        model.var(Role::Controls),
        model.var(Role::Params),
    ) else {
        unreachable!("checked: states, controls and params are declared")
    };
    let (nx, nu, np) = (
        states.fields.len(),
        controls.fields.len(),
        params.fields.len(),
    );

    let module_doc = crate::docs::module_doc(model);
    let mut items = crate::docs::documented_items(model);
    let literal_wrapper =
        crate::literals::rewrite(&mut items).then(|| crate::literals::wrapper(&rt));
    let items = items.iter().map(|item| match item {
        // Field names are the model's variable names, in the case the user writes them (`X`, `N`).
        Item::Struct(s) if model.var_named(&s.ident).is_some() => {
            quote!(#[derive(Clone, Copy, Debug, PartialEq)] #[allow(non_snake_case)] #s)
        }
        other => quote!(#other),
    });
    let conversions = model.vars.iter().map(|v| conversions(&rt, v));

    let (state_t, control_t, params_t) = (&states.ident, &controls.ident, &params.ident);
    let state_names = names(states);
    let control_names = names(controls);
    let param_names = names(params);
    let param_docs = params.fields.iter().map(|f| f.attrs.docs.join(" "));
    let defaults: Vec<TokenStream> = params
        .fields
        .iter()
        .map(|f| number(f.attrs.default.unwrap_or(0.0)))
        .collect();
    let param_fields: Vec<&Ident> = params.fields.iter().map(|f| &f.ident).collect();
    let lower: Vec<TokenStream> = controls
        .fields
        .iter()
        .map(|f| number(f.attrs.bounds.map_or(f64::NEG_INFINITY, |b| b.lower)))
        .collect();
    let upper: Vec<TokenStream> = controls
        .fields
        .iter()
        .map(|f| number(f.attrs.bounds.map_or(f64::INFINITY, |b| b.upper)))
        .collect();
    let control_fields: Vec<&Ident> = controls.fields.iter().map(|f| &f.ident).collect();
    let angles = states.fields.iter().map(|f| f.attrs.angle);
    let substeps = Literal::usize_unsuffixed(model.args.substeps);

    // Stage output: the user's `output`, or y = [x; u].
    let (ny, output_names, output_body, identity_output) = match (
        &model.output,
        model.var(Role::Output),
    ) {
        (Some(_), Some(out)) => (
            out.fields.len(),
            names(out),
            quote!(output(&#state_t::from_array(*x), &#control_t::from_array(*u), &#params_t::from_array(*p)).to_array()),
            false,
        ),
        _ => {
            let mut all = names(states);
            all.extend(names(controls));
            (
                nx + nu,
                all,
                quote!({
                    let _ = p;
                    ::core::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] })
                }),
                true,
            )
        }
    };
    // Terminal output: the user's `terminal_output`, or y_N = x.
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
    let (nyn, terminal_names, terminal_body, identity_terminal) = match terminal_var {
        Some(var) => (
            var.fields.len(),
            names(var),
            quote!(terminal_output(&#state_t::from_array(*x), &#params_t::from_array(*p)).to_array()),
            false,
        ),
        None => (
            nx,
            names(states),
            quote!({
                let _ = p;
                *x
            }),
            true,
        ),
    };

    let (nx_l, nu_l, np_l, ny_l, nyn_l) = (
        Literal::usize_unsuffixed(nx),
        Literal::usize_unsuffixed(nu),
        Literal::usize_unsuffixed(np),
        Literal::usize_unsuffixed(ny),
        Literal::usize_unsuffixed(nyn),
    );

    quote! {
        #module_doc
        #(#attrs)*
        #vis mod #ident {
            #(#items)*
            #literal_wrapper

            /// Number of states.
            pub const NX: usize = #nx_l;
            /// Number of controls.
            pub const NU: usize = #nu_l;
            /// Number of parameter slots.
            pub const NP: usize = #np_l;
            /// Number of stage outputs of the least-squares cost.
            pub const NY: usize = #ny_l;
            /// Number of terminal outputs of the least-squares cost.
            pub const NYN: usize = #nyn_l;
            /// Names of the stage outputs, in vector order.
            pub const OUTPUT_NAMES: [&str; NY] = [#(#output_names),*];
            /// Names of the terminal outputs, in vector order.
            pub const TERMINAL_OUTPUT_NAMES: [&str; NYN] = [#(#terminal_names),*];

            #(#conversions)*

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

            #[automatically_derived]
            impl #control_t<f64> {
                /// Lower bounds (`#[bounds]`; `-inf` where none is given).
                pub const LOWER: Self = Self { #(#control_fields: #lower),* };
                /// Upper bounds (`#[bounds]`; `+inf` where none is given).
                pub const UPPER: Self = Self { #(#control_fields: #upper),* };
            }

            /// The model as a type: the runtime's integrators, Jacobians and solvers are generic
            /// over it.
            #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
            pub struct Model;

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

            /// The multiple-shooting SQP / SQP-RTI solver of this model:
            /// `Solver::new(oc::sqp::SolverConfig::new(horizon, dt))`.
            pub type Solver = #rt::sqp::Solver<Model, NX, NU, NP, NY, NYN>;

            /// The RK4 map of this model linearised at a point.
            pub type Linearisation = #rt::integrator::Linearisation<NX, NU>;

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
