//! # oc-capi-macros
//!
//! The step of `oc_capi::c_api!` that a declarative macro cannot take: the module of a model's C
//! functions is named `oc_<name>`, after the symbols' prefix, and `macro_rules!` cannot join two
//! identifiers. Naming the module `<name>` itself would collide with the model's own module when
//! both have the same name, as in `c_api!(quad2d, crate::quad2d)`.
//!
//! Users reach this through `oc_capi::c_api!` only; it is no interface of its own.
#![deny(missing_docs)]

use proc_macro::{Delimiter, Group, Ident, Literal, Punct, Spacing, Span, TokenStream, TokenTree};

/// `prefixed_module! { #[attr]* vis mod name { … } }` is the same module named `oc_name` (the
/// identifier keeps the span of `name`, so it is defined where the caller wrote `name`).
///
/// Anything else is a `compile_error!`.
#[doc(hidden)]
#[proc_macro]
pub fn prefixed_module(input: TokenStream) -> TokenStream {
    let mut out = Vec::new();
    let mut tokens = input.into_iter();
    let mut renamed = false;
    while let Some(t) = tokens.next() {
        let is_mod = matches!(&t, TokenTree::Ident(i) if i.to_string() == "mod");
        out.push(t);
        if is_mod {
            match tokens.next() {
                Some(TokenTree::Ident(name)) => {
                    let prefixed = Ident::new(&format!("oc_{name}"), name.span());
                    out.push(TokenTree::Ident(prefixed));
                    renamed = true;
                    out.extend(tokens);
                    break;
                }
                other => return error("expected a module name after `mod`", other),
            }
        }
    }
    if renamed {
        out.into_iter().collect()
    } else {
        error("expected `mod name { … }`", None)
    }
}

/// `compile_error!("…");` at `at` (or at the call site).
fn error(message: &str, at: Option<TokenTree>) -> TokenStream {
    let span = at.map_or_else(Span::call_site, |t| t.span());
    let mut message = Literal::string(message);
    message.set_span(span);
    let mut bang = Punct::new('!', Spacing::Alone);
    bang.set_span(span);
    let mut body = Group::new(Delimiter::Parenthesis, TokenTree::Literal(message).into());
    body.set_span(span);
    [
        TokenTree::Ident(Ident::new("compile_error", span)),
        TokenTree::Punct(bang),
        TokenTree::Group(body),
        TokenTree::Punct(Punct::new(';', Spacing::Alone)),
    ]
    .into_iter()
    .collect()
}
