//! Stage 1: syntax → the macro's own description of a model ([`Model`]), keeping the original
//! syntax for spans. Only the grammar is enforced here; rules between the parts are in `check`.

use syn::{Attribute, Fields, Generics, Ident, Item, ItemFn, ItemMod, ItemStruct, Type};

use crate::attr::{parse_field_attrs, parse_model_args, FieldAttrs, ModelArgs, Role};
use crate::ctxt::Ctxt;

/// A parsed model module.
pub(crate) struct Model {
    pub(crate) module: ItemMod,
    pub(crate) args: ModelArgs,
    /// The module's items in order, marked structs cleaned of the model's attributes.
    pub(crate) items: Vec<Item>,
    pub(crate) vars: Vec<VarStruct>,
    pub(crate) dynamics: Option<ItemFn>,
    pub(crate) output: Option<ItemFn>,
    pub(crate) terminal_output: Option<ItemFn>,
    pub(crate) path_constraints: Option<ItemFn>,
    pub(crate) terminal_constraints: Option<ItemFn>,
}

/// A struct marked `#[states]`, `#[controls]`, `#[params]`, `#[output]`, `#[terminal_output]`,
/// `#[path_constraints]` or `#[terminal_constraints]`.
pub(crate) struct VarStruct {
    pub(crate) role: Role,
    pub(crate) marker: Attribute,
    pub(crate) ident: Ident,
    pub(crate) generics: Generics,
    pub(crate) fields: Vec<VarField>,
    /// Set when the struct is not a struct with named fields.
    pub(crate) not_named: Option<proc_macro2::TokenStream>,
}

/// One named field of a marked struct.
pub(crate) struct VarField {
    pub(crate) ident: Ident,
    pub(crate) ty: Type,
    pub(crate) attrs: FieldAttrs,
}

impl Model {
    pub(crate) fn var(&self, role: Role) -> Option<&VarStruct> {
        self.vars.iter().find(|v| v.role == role)
    }

    /// The marked struct called `ident`, if any.
    pub(crate) fn var_named(&self, ident: &Ident) -> Option<&VarStruct> {
        self.vars.iter().find(|v| &v.ident == ident)
    }
}

impl VarStruct {
    /// The struct's single type parameter (the scalar), if it has exactly one.
    pub(crate) fn scalar_param(&self) -> Option<&Ident> {
        let mut types = self.generics.type_params();
        match (types.next(), types.next()) {
            (Some(t), None) if self.generics.params.len() == 1 => Some(&t.ident),
            _ => None,
        }
    }
}

pub(crate) fn parse(
    cx: &Ctxt,
    args: proc_macro2::TokenStream,
    input: proc_macro2::TokenStream,
) -> Option<Model> {
    let module: ItemMod = match syn::parse2(input) {
        Ok(m) => m,
        Err(e) => {
            cx.syn_error(syn::Error::new(
                e.span(),
                "#[oc::model] applies to a module: `pub mod name { … }`",
            ));
            return None;
        }
    };
    let args = parse_model_args(cx, args);
    let Some((_, content)) = &module.content else {
        cx.error_spanned_by(
            &module,
            "#[oc::model] needs an inline module body: `mod name { … }`, not `mod name;`",
        );
        return None;
    };

    let mut model = Model {
        module: module.clone(),
        args,
        items: Vec::with_capacity(content.len()),
        vars: Vec::new(),
        dynamics: None,
        output: None,
        terminal_output: None,
        path_constraints: None,
        terminal_constraints: None,
    };
    for item in content {
        match item {
            Item::Struct(s) => match marker_of(cx, s) {
                Some((role, marker)) => {
                    let (var, cleaned) = parse_var_struct(cx, role, marker, s);
                    model.vars.push(var);
                    model.items.push(Item::Struct(cleaned));
                }
                None => model.items.push(item.clone()),
            },
            Item::Fn(f) => {
                let slot = match f.sig.ident.to_string().as_str() {
                    "dynamics" => Some(&mut model.dynamics),
                    "output" => Some(&mut model.output),
                    "terminal_output" => Some(&mut model.terminal_output),
                    "path_constraints" => Some(&mut model.path_constraints),
                    "terminal_constraints" => Some(&mut model.terminal_constraints),
                    _ => None,
                };
                if let Some(slot) = slot {
                    *slot = Some(f.clone());
                }
                model.items.push(item.clone());
            }
            _ => model.items.push(item.clone()),
        }
    }
    Some(model)
}

/// The model marker on a struct; more than one marker is an error.
fn marker_of(cx: &Ctxt, s: &ItemStruct) -> Option<(Role, Attribute)> {
    let mut found: Option<(Role, Attribute)> = None;
    for attr in &s.attrs {
        if let Some(role) = Role::of_marker(attr) {
            if !matches!(attr.meta, syn::Meta::Path(_)) {
                cx.error_spanned_by(attr, format!("`#[{}]` takes no arguments", role.marker()));
            }
            if let Some((first, _)) = &found {
                cx.error_spanned_by(
                    attr,
                    format!(
                        "a struct is either `#[{}]` or `#[{}]`, not both",
                        first.marker(),
                        role.marker()
                    ),
                );
            } else {
                found = Some((role, attr.clone()));
            }
        }
    }
    found
}

fn parse_var_struct(
    cx: &Ctxt,
    role: Role,
    marker: Attribute,
    s: &ItemStruct,
) -> (VarStruct, ItemStruct) {
    let mut cleaned = s.clone();
    cleaned.attrs.retain(|a| Role::of_marker(a).is_none());
    let mut var = VarStruct {
        role,
        marker,
        ident: s.ident.clone(),
        generics: s.generics.clone(),
        fields: Vec::new(),
        not_named: None,
    };
    match &mut cleaned.fields {
        Fields::Named(named) => {
            for field in named.named.iter_mut() {
                let attrs = parse_field_attrs(cx, role, &field.attrs);
                field.attrs = attrs.passthrough.clone();
                if let Some(ident) = &field.ident {
                    var.fields.push(VarField {
                        ident: ident.clone(),
                        ty: field.ty.clone(),
                        attrs,
                    });
                }
            }
        }
        other => var.not_named = Some(quote::ToTokens::to_token_stream(other)),
    }
    if var.not_named.is_some() && matches!(s.fields, Fields::Unit) {
        var.not_named = Some(quote::ToTokens::to_token_stream(&s.ident));
    }
    (var, cleaned)
}
