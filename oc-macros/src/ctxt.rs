//! Error collector: every rule reports at its token and the user sees all errors at once
//! (after serde_derive's `internals/ctxt.rs`).

use std::cell::RefCell;

use proc_macro2::TokenStream;
use quote::ToTokens;

/// Collects `syn::Error`s during parse and check.
pub(crate) struct Ctxt {
    errors: RefCell<Vec<syn::Error>>,
}

impl Ctxt {
    pub(crate) fn new() -> Self {
        Ctxt {
            errors: RefCell::new(Vec::new()),
        }
    }

    /// Reports `msg` at the tokens of `at`.
    pub(crate) fn error_spanned_by<T: ToTokens, M: std::fmt::Display>(&self, at: T, msg: M) {
        self.errors
            .borrow_mut()
            .push(syn::Error::new_spanned(at.into_token_stream(), msg));
    }

    /// Records an error produced by syn.
    pub(crate) fn syn_error(&self, err: syn::Error) {
        self.errors.borrow_mut().push(err);
    }

    /// `Ok` when nothing was reported, else all errors as `compile_error!` tokens.
    pub(crate) fn finish(self) -> Result<(), TokenStream> {
        let errors = self.errors.into_inner();
        if errors.is_empty() {
            Ok(())
        } else {
            Err(errors.into_iter().map(|e| e.to_compile_error()).collect())
        }
    }
}
