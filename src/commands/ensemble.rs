//! `bondlab run` on several MPI ranks (cargo feature `mpi`): the [`Link`] of
//! [`specimens::scene::ensemble`] over MPI point-to-point messages.
//!
//! Launched by `mpiexec.mpich -n N bondlab run SCENE.toml ...`, rank 0 runs the scene and the
//! other ranks serve it; launched alone (or by `mpiexec -n 1`) the run is the single-process
//! one. Every MPI call is made by one thread at a time (MPI_THREAD_SERIALIZED): rank 0's
//! scene runs in a rayon pool, not on the thread that initialised MPI.

use anyhow::{Result, bail};
use mpi::Rank;
use mpi::point_to_point::{Destination, MatchedReceiveVec, Message, Source, Status};
use mpi::topology::{Communicator, SimpleCommunicator};
use specimens::scene::ensemble::Link;

/// Tag of rank 0's messages to the others (work, stop).
const TAG_WORK: i32 = 1;
/// Tag of the others' messages to rank 0 (a finished unit).
const TAG_DONE: i32 = 2;

/// MPI, initialised for the run; finalised when dropped.
pub struct Mpi {
    // Drop order: the communicator before the universe (which finalises MPI).
    link: MpiLink,
    _universe: mpi::environment::Universe,
}

/// The link between the ranks of `MPI_COMM_WORLD`.
pub struct MpiLink {
    world: SimpleCommunicator,
    host: String,
}

// SAFETY: the communicator is a handle that MPI lets any thread use when the calls are
// serialised, which MPI_THREAD_SERIALIZED (checked at start) promises and this program keeps:
// only the thread holding `&mut MpiLink` calls MPI.
unsafe impl Send for MpiLink {}

impl Mpi {
    /// Initialises MPI. An error when the library cannot give serialised threading, or when
    /// an Open MPI launcher started this MPICH program (it then sees N separate one-rank
    /// worlds, which would all write the same output folder).
    pub fn start() -> Result<Mpi> {
        let Some((universe, threading)) =
            mpi::initialize_with_threading(mpi::Threading::Serialized)
        else {
            bail!("MPI: already initialised");
        };
        if threading < mpi::Threading::Serialized {
            bail!("MPI: the library gives thread level {threading:?}; bondlab needs Serialized");
        }
        let world = universe.world();
        if world.size() == 1
            && let Some(n) = std::env::var("OMPI_COMM_WORLD_SIZE")
                .ok()
                .and_then(|v| v.parse::<u32>().ok())
                .filter(|&n| n > 1)
        {
            bail!(
                "MPI: started by Open MPI's launcher as one of {n} processes, but this bondlab \
                 is built on MPICH and sees a world of 1: launch it with `mpiexec.mpich -n {n}`"
            );
        }
        let host = mpi::environment::processor_name().unwrap_or_else(|_| "?".into());
        Ok(Mpi {
            link: MpiLink { world, host },
            _universe: universe,
        })
    }

    /// The link to the other ranks.
    pub fn link(&mut self) -> &mut MpiLink {
        &mut self.link
    }

    /// Ends every rank at once with `code` (when rank 0 cannot tell the others to stop
    /// because they may be busy).
    pub fn abort(&self, code: i32) -> ! {
        self.link.world.abort(code)
    }
}

impl Link for MpiLink {
    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn host(&self) -> String {
        self.host.clone()
    }

    fn send(&mut self, to: usize, bytes: &[u8]) -> specimens::Result<()> {
        if i32::try_from(bytes.len()).is_err() {
            return Err(specimens::SpecimenError::InvalidInput {
                what: "ensemble message".into(),
                value: format!("{} bytes", bytes.len()),
                allowed: "under 2 GiB".into(),
            });
        }
        let tag = if self.rank() == 0 { TAG_WORK } else { TAG_DONE };
        self.world
            .process_at_rank(to as Rank)
            .send_with_tag(bytes, tag);
        Ok(())
    }

    fn try_receive(&mut self) -> specimens::Result<Option<(usize, Vec<u8>)>> {
        let got: Option<(Message, Status)> = self
            .world
            .any_process()
            .immediate_matched_probe_with_tag(TAG_DONE);
        Ok(got.map(|(msg, status)| {
            let from = status.source_rank() as usize;
            let (bytes, _) = (msg, status).matched_receive_vec::<u8>();
            (from, bytes)
        }))
    }

    fn receive_from_root(&mut self) -> specimens::Result<Vec<u8>> {
        let (bytes, _) = self
            .world
            .process_at_rank(0)
            .receive_vec_with_tag::<u8>(TAG_WORK);
        Ok(bytes)
    }
}
