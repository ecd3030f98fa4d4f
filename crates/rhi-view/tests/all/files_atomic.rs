//! An atomic file appears whole or not at all, and a dropped one leaves no trace.

use std::io::Write;
use std::path::PathBuf;

use rhi_view::ViewError;
use rhi_view::files::{AtomicFile, temporaries, write_atomic};

use crate::files_support;

fn folder(name: &str) -> PathBuf {
    files_support::folder("files", name)
}

use files_support::names;

#[test]
fn write_atomic_replaces_the_file_and_leaves_nothing_else() {
    let dir = folder("write");
    let path = dir.join("table.csv");
    write_atomic(&path, b"a,b\n1,2\n").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
    write_atomic(&path, b"a,b\n3,4\n5,6\n").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n3,4\n5,6\n");
    assert_eq!(names(&dir), ["table.csv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_final_path_keeps_its_old_content_until_the_commit() {
    let dir = folder("commit");
    let path = dir.join("out.json");
    std::fs::write(&path, b"old").unwrap();
    let mut file = AtomicFile::create(&path).unwrap();
    let temporary = file.temporary_path().to_path_buf();
    let pattern = format!(".out.json.tmp-{}-", std::process::id());
    let temporary_name = temporary
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(temporary_name.starts_with(&pattern), "{temporary_name}");
    assert_eq!(
        temporary.parent(),
        Some(dir.as_path()),
        "beside the final path"
    );
    // 1 MiB, more than any buffer: part of it is in the temporary before the commit.
    let data = vec![b'x'; 1 << 20];
    file.write_all(&data).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"old");
    assert!(std::fs::metadata(&temporary).unwrap().len() > 0);
    assert_eq!(file.commit().unwrap(), path);
    assert_eq!(std::fs::read(&path).unwrap().len(), 1 << 20);
    assert!(!temporary.exists());
    assert_eq!(names(&dir), ["out.json"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_dropped_uncommitted_file_removes_its_temporary_and_keeps_the_old_file() {
    // The crash of a writer that unwinds (an error returned with `?`, a panic).
    let dir = folder("drop");
    let path = dir.join("trials.csv");
    std::fs::write(&path, b"seed\n1\n").unwrap();
    let outcome = std::panic::catch_unwind(|| {
        let mut file = AtomicFile::create(&path).unwrap();
        file.write_all(&vec![b'y'; 100_000]).unwrap();
        file.flush().unwrap();
        panic!("injected failure mid-write");
    });
    assert!(outcome.is_err());
    assert_eq!(std::fs::read(&path).unwrap(), b"seed\n1\n");
    assert_eq!(names(&dir), ["trials.csv"]);

    // Without an old file, nothing at all is left.
    let fresh = dir.join("fresh.csv");
    let mut file = AtomicFile::create(&fresh).unwrap();
    file.write_all(b"partial").unwrap();
    drop(file);
    assert!(!fresh.exists());
    assert_eq!(names(&dir), ["trials.csv"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_killed_writer_leaves_only_its_temporary_which_temporaries_finds() {
    // `mem::forget` skips the destructor, like a process killed outright.
    let dir = folder("forget");
    let path = dir.join("log.mcap");
    std::fs::write(&path, b"finished").unwrap();
    let mut first = AtomicFile::create(&path).unwrap();
    first.write_all(b"half").unwrap();
    first.flush().unwrap();
    let leftover = first.temporary_path().to_path_buf();
    std::mem::forget(first);
    assert_eq!(std::fs::read(&path).unwrap(), b"finished");
    assert_eq!(std::fs::read(&leftover).unwrap(), b"half");
    assert_eq!(temporaries(&path).unwrap(), std::slice::from_ref(&leftover));
    // Another file's temporaries are not this one's.
    assert!(temporaries(dir.join("log")).unwrap().is_empty());

    // A later writer takes another name and does not touch the leftover.
    let second = AtomicFile::create(&path).unwrap();
    assert_ne!(second.temporary_path(), leftover.as_path());
    second.commit().unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"");
    assert_eq!(temporaries(&path).unwrap(), [leftover]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_folder_is_an_io_error_naming_the_file() {
    let path = std::env::temp_dir()
        .join("rhi-files-no-such-folder")
        .join("x.csv");
    match write_atomic(&path, b"1") {
        Err(ViewError::Io { path: named, .. }) => {
            assert_eq!(named.parent(), path.parent());
            assert!(named.to_string_lossy().contains(".x.csv.tmp-"), "{named:?}");
        }
        other => panic!("{other:?}"),
    }
    assert!(temporaries(&path).unwrap().is_empty());
}
