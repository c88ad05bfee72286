//! Empty on purpose: this crate exists for the link flags its build script prints.
