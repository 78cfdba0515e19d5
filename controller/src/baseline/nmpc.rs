//! stub
#![allow(missing_docs)]
pub struct Nmpc;
pub struct NmpcSettings;
pub struct NmpcWeights;
