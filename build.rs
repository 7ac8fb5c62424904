//! The git commit the binary is built from, as the environment variable
//! `DROPMPI_COMMIT` (`src/io/provenance.rs`): `git rev-parse HEAD`, with
//! `-dirty` when `git status --porcelain --untracked-files=no` lists changes to tracked files, or "unknown" when
//! git or `.git` is missing (a tarball build). The script reruns when HEAD,
//! the branch it points to, the packed refs or the index move, and when the
//! sources change: the commit stays fresh without a rerun on every build.

use std::path::Path;
use std::process::Command;

/// `git ARGS...` in `dir`: its trimmed stdout, `None` when it fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        // `git status` must not refresh the index: a rewritten index would
        // trigger this script again on the next build.
        .arg("--no-optional-locks")
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let dir = Path::new(&manifest);
    for source in ["build.rs", "Cargo.toml", "Cargo.lock", "src"] {
        println!("cargo:rerun-if-changed={source}");
    }
    // `.git` is a directory, or in a worktree a file naming one.
    let commit = if dir.join(".git").exists() {
        git(dir, &["rev-parse", "HEAD"]).filter(|c| !c.is_empty())
    } else {
        None
    };
    let commit = match commit {
        Some(c) => {
            // HEAD and the ref it points to, where git keeps them (in a
            // worktree HEAD is per worktree, the refs are shared).
            let mut watched = vec!["HEAD".to_string(), "packed-refs".to_string(), "index".to_string()];
            if let Some(r) = git(dir, &["symbolic-ref", "-q", "HEAD"]) {
                watched.push(r);
            }
            for name in watched {
                if let Some(p) = git(dir, &["rev-parse", "--git-path", &name]) {
                    let p = dir.join(p);
                    if p.exists() {
                        println!("cargo:rerun-if-changed={}", p.display());
                    }
                }
            }
            match git(dir, &["status", "--porcelain", "--untracked-files=no"]) {
                Some(s) if s.is_empty() => c,
                Some(_) => format!("{c}-dirty"),
                None => c,
            }
        }
        None => "unknown".to_string(),
    };
    println!("cargo:rustc-env=DROPMPI_COMMIT={commit}");
}
