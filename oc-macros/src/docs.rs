//! Doc comments are the user's choice: a crate with `#![deny(missing_docs)]` must still accept a
//! model written without any. The user's items are re-emitted with a generated doc where the macro
//! knows what the item is (the module, the marked structs and their fields, the model functions),
//! and with a local `#[allow(missing_docs)]` where it does not (helper constants, functions, …).
//! Items that carry a doc comment are left as written.

use syn::{parse_quote, Attribute, Ident, Item, ItemStruct};

use crate::attr::Role;
use crate::parse::Model;

/// Whether `attrs` hold a doc comment (`///`, `//!` or `#[doc = …]`).
pub(crate) fn has_doc(attrs: &[Attribute]) -> bool {
    attrs.iter().any(|a| a.path().is_ident("doc"))
}

/// `doc` as a doc attribute, first in `attrs`, unless `attrs` already hold a doc comment.
fn ensure_doc(attrs: &mut Vec<Attribute>, doc: &str) {
    if !has_doc(attrs) {
        attrs.insert(0, doc_attr(doc));
    }
}

/// `#[doc = " …"]` (with the space a `///` comment has).
fn doc_attr(doc: &str) -> Attribute {
    let doc = format!(" {doc}");
    parse_quote!(#[doc = #doc])
}

/// The doc of the model module when the user wrote none.
pub(crate) fn module_doc(model: &Model) -> Option<Attribute> {
    (!has_doc(&model.module.attrs)).then(|| {
        doc_attr(&format!(
            "The `{}` model, expanded by `#[oc::model]`.",
            model.module.ident
        ))
    })
}

/// The module's items with a doc, or a local `allow(missing_docs)`, on every item that lacks one.
pub(crate) fn documented_items(model: &Model) -> Vec<Item> {
    let name = &model.module.ident;
    model
        .items
        .iter()
        .map(|item| {
            let mut item = item.clone();
            match &mut item {
                Item::Struct(s) => match model.var_named(&s.ident) {
                    Some(var) => document_var_struct(name, var.role, s),
                    None => allow_undocumented(&mut s.attrs),
                },
                Item::Fn(f) => match model_fn_doc(name, &f.sig.ident) {
                    Some(doc) => ensure_doc(&mut f.attrs, &doc),
                    None => allow_undocumented(&mut f.attrs),
                },
                other => {
                    if let Some(attrs) = documentable_attrs(other) {
                        allow_undocumented(attrs);
                    }
                }
            }
            item
        })
        .collect()
}

/// A marked struct and its fields: "The state vector of `cart_pole`: …", "State `pos` of …".
fn document_var_struct(model: &Ident, role: Role, s: &mut ItemStruct) {
    let fields: Vec<String> = s
        .fields
        .iter()
        .filter_map(|f| f.ident.as_ref().map(|i| format!("`{i}`")))
        .collect();
    let what = match role {
        Role::States => "The state vector",
        Role::Controls => "The control vector",
        Role::Params => "The parameter slots",
        Role::Output => "The stage output of the least-squares cost",
        Role::TerminalOutput => "The terminal output of the least-squares cost",
        Role::PathConstraints => "The path constraints `h(x, u, p)`, one row per field",
        Role::TerminalConstraints => "The terminal constraints `h_N(x, p)`, one row per field",
    };
    ensure_doc(
        &mut s.attrs,
        &format!("{what} of `{model}`: {}.", fields.join(", ")),
    );
    let noun = role.noun();
    let capitalised = format!("{}{}", noun[..1].to_uppercase(), &noun[1..]);
    for field in s.fields.iter_mut() {
        if let Some(ident) = &field.ident {
            let doc = format!("{capitalised} `{ident}` of `{model}`.");
            ensure_doc(&mut field.attrs, &doc);
        }
    }
}

/// The doc of `dynamics`, `output` and `terminal_output`; `None` for the user's other functions.
fn model_fn_doc(model: &Ident, f: &Ident) -> Option<String> {
    let what = match f.to_string().as_str() {
        "dynamics" => "The continuous-time dynamics `x_dot = f(x, u, p)`",
        "output" => "The stage output `y(x, u, p)` of the least-squares cost",
        "terminal_output" => "The terminal output `y_N(x, p)` of the least-squares cost",
        "path_constraints" => "The path constraints `h(x, u, p)` (stages 0..N-1)",
        "terminal_constraints" => "The terminal constraints `h_N(x, p)`",
        _ => return None,
    };
    Some(format!("{what} of `{model}`."))
}

/// A local `#[allow(missing_docs)]` on an item without a doc comment: the macro cannot say what
/// a helper is.
fn allow_undocumented(attrs: &mut Vec<Attribute>) {
    if !has_doc(attrs) {
        attrs.push(parse_quote!(#[allow(missing_docs)]));
    }
}

/// The attributes of an item `missing_docs` applies to (or to what it holds, as for an `impl`).
fn documentable_attrs(item: &mut Item) -> Option<&mut Vec<Attribute>> {
    match item {
        Item::Const(i) => Some(&mut i.attrs),
        Item::Enum(i) => Some(&mut i.attrs),
        Item::Impl(i) => Some(&mut i.attrs),
        Item::Mod(i) => Some(&mut i.attrs),
        Item::Static(i) => Some(&mut i.attrs),
        Item::Trait(i) => Some(&mut i.attrs),
        Item::TraitAlias(i) => Some(&mut i.attrs),
        Item::Type(i) => Some(&mut i.attrs),
        Item::Union(i) => Some(&mut i.attrs),
        _ => None,
    }
}
