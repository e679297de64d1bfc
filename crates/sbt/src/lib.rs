//! # person-search-sbt
//!
//! Stochastic behavior trees (SBT): the tree model, leaf laws and analysis engines.
