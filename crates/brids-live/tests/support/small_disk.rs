//! A small file system to fill: the live log on a full disk (the fault tests and the
//! `halt_latency` bench).

/// A 64 KiB tmpfs mounted on a fresh directory (root only), unmounted when dropped.
pub struct SmallDisk {
    pub dir: tempfile::TempDir,
    pub mounted: bool,
}

impl SmallDisk {
    pub fn mount() -> SmallDisk {
        let dir = tempfile::tempdir().unwrap();
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(dir.path())
            .status()
            .is_ok_and(|s| s.success());
        SmallDisk { dir, mounted }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        if self.mounted {
            let _ = std::process::Command::new("umount")
                .arg(self.dir.path())
                .status();
        }
    }
}
