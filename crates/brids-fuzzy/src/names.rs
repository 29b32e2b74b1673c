//! Variables and their terms looked up by name in constant time: validating or compiling
//! a file of many rules would otherwise scan the variable and term lists once per atom,
//! which is quadratic when a variable has many terms.

use crate::spec::NamedTerm;
use std::collections::HashMap;

/// Positions of variables, and of each variable's terms, by name. Where a name is
/// declared twice the first declaration wins (validation reports the second).
#[derive(Debug)]
pub(crate) struct NameIndex<'a> {
    vars: HashMap<&'a str, usize>,
    terms: Vec<HashMap<&'a str, usize>>,
}

impl<'a> NameIndex<'a> {
    /// Indexes `vars`, given as (name, terms) in declaration order.
    pub(crate) fn new(vars: impl IntoIterator<Item = (&'a str, &'a [NamedTerm])>) -> Self {
        let mut index = NameIndex {
            vars: HashMap::new(),
            terms: Vec::new(),
        };
        for (i, (name, terms)) in vars.into_iter().enumerate() {
            index.vars.entry(name).or_insert(i);
            let mut by_name = HashMap::with_capacity(terms.len());
            for (j, t) in terms.iter().enumerate() {
                by_name.entry(t.name.as_str()).or_insert(j);
            }
            index.terms.push(by_name);
        }
        index
    }

    /// The position of the variable called `name`.
    pub(crate) fn var(&self, name: &str) -> Option<usize> {
        self.vars.get(name).copied()
    }

    /// The position of term `name` in variable `var`'s list.
    pub(crate) fn term(&self, var: usize, name: &str) -> Option<usize> {
        self.terms.get(var)?.get(name).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::term::Term;

    #[test]
    fn the_first_declaration_wins() {
        let t = |n: &str| NamedTerm::new(n, Term::Singleton(0.0));
        let a = [t("lo"), t("hi"), t("lo")];
        let b = [t("mid")];
        let index = NameIndex::new([("x", &a[..]), ("y", &b[..]), ("x", &b[..])]);
        assert_eq!(index.var("x"), Some(0));
        assert_eq!(index.var("y"), Some(1));
        assert_eq!(index.var("z"), None);
        assert_eq!(index.term(0, "lo"), Some(0));
        assert_eq!(index.term(0, "hi"), Some(1));
        assert_eq!(index.term(1, "mid"), Some(0));
        assert_eq!(index.term(1, "lo"), None);
        assert_eq!(index.term(7, "lo"), None);
    }
}
