//! Putting the next beetle on the table between episodes: a person at the terminal
//! ("place beetle 2, press Enter") or, for the fake lab, a request on its control
//! socket. The live world waits on [`Placement::place`] at every reset.

use crate::LiveError;
use std::io::{BufRead, Write};

/// Whoever places the beetle.
pub trait Placement: Send {
    /// Waits until beetle `beetle` (0-based) is on the table for an episode seeded with
    /// `seed`.
    fn place(&mut self, beetle: usize, seed: u64) -> Result<(), LiveError>;
}

/// A person at the terminal: a prompt on `out`, Enter on `input`.
pub struct Person<R, W> {
    input: R,
    out: W,
}

impl<R: BufRead + Send, W: Write + Send> Person<R, W> {
    /// A person answering on `input`, prompted on `out`.
    pub fn new(input: R, out: W) -> Self {
        Self { input, out }
    }
}

impl<R: BufRead + Send, W: Write + Send> Placement for Person<R, W> {
    fn place(&mut self, beetle: usize, _seed: u64) -> Result<(), LiveError> {
        let io = |e| LiveError::io("the terminal", e);
        write!(
            self.out,
            "place beetle {} at the start, then press Enter: ",
            beetle + 1
        )
        .and_then(|()| self.out.flush())
        .map_err(io)?;
        let mut line = String::new();
        if self.input.read_line(&mut line).map_err(io)? == 0 {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "the terminal closed while waiting for the beetle to be placed",
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_is_prompted_with_the_beetles_number_and_enter_places_it() {
        let mut out = Vec::new();
        Person::new(&b"\n"[..], &mut out).place(1, 9).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "place beetle 2 at the start, then press Enter: "
        );
        // A closed terminal is an error, not a placement.
        let err = Person::new(&b""[..], Vec::new()).place(0, 9).unwrap_err();
        assert!(err.to_string().contains("terminal closed"), "{err}");
    }
}
