//! Putting the next beetle on the table between episodes: a person at the terminal
//! ("place beetle 2, press Enter") or, for the fake lab, a request on its control
//! socket. The live world waits on [`Placement::place`] at every reset.

use crate::LiveError;
use crate::rig::TableHand;
use std::io::{BufRead, Write};
use std::net::SocketAddr;
use std::time::Duration;

/// How long the fake lab may take to place a beetle, wall.
pub const FAKE_LAB_PLACE_TIMEOUT: Duration = Duration::from_secs(30);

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

/// The fake lab's table (`brids fake-lab`): a placement request on its loopback
/// control socket, through [`crate::table::place`].
pub struct FakeLabTable {
    control: SocketAddr,
}

impl Placement for FakeLabTable {
    fn place(&mut self, beetle: usize, seed: u64) -> Result<(), LiveError> {
        let beetle = u32::try_from(beetle)
            .map_err(|_| LiveError::BadCall(format!("beetle {beetle} is out of range")))?;
        crate::table::place(self.control, beetle, seed, FAKE_LAB_PLACE_TIMEOUT)
    }
}

/// The placement a rig's `table` names: `None` for a person (who confirms on the
/// operator console), the fake lab's control socket otherwise.
pub fn from_rig(table: &TableHand) -> Result<Option<Box<dyn Placement>>, LiveError> {
    match table {
        TableHand::Person => Ok(None),
        TableHand::FakeLab { control } => {
            let control = control.parse().map_err(|e| LiveError::InvalidRig {
                origin: "the rig".into(),
                problems: vec![format!("table.control = {control:?}: {e}")],
            })?;
            Ok(Some(Box::new(FakeLabTable { control })))
        }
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
