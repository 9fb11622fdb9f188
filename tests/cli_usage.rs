//! The command line as a user meets it: help, usage errors (exit 2).

use std::process::{Command, Output};

fn mrvis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mrvis"))
        .args(args)
        .output()
        .expect("the mrvis binary runs")
}

#[test]
fn help_lists_the_commands_and_exits_zero() {
    let out = mrvis(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for cmd in ["demo"] {
        assert!(text.contains(cmd), "help does not mention {cmd}:\n{text}");
    }
}

#[test]
fn no_command_or_an_unknown_one_is_a_usage_error() {
    for args in [
        &[][..],
        &["frobnicate"][..],
        &["demo", "--no-such-flag"][..],
    ] {
        let out = mrvis(args);
        assert_eq!(out.status.code(), Some(2), "args {args:?}");
        assert!(
            !out.stderr.is_empty(),
            "a usage message is printed for {args:?}"
        );
    }
}
