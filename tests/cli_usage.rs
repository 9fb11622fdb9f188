//! The command line as a user meets it: help for every command, usage
//! errors exit 2 with a message.

#[path = "support/cli.rs"]
mod cli_common;
use cli_common::{mrvis, stderr, stdout};

const COMMANDS: &[&str] = &["demo", "compare", "choose", "sweep", "validate", "inspect"];

#[test]
fn help_lists_the_commands_and_exits_zero() {
    let out = mrvis(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = stdout(&out);
    for cmd in COMMANDS {
        assert!(text.contains(cmd), "help does not mention {cmd}:\n{text}");
    }
}

#[test]
fn every_command_has_help_for_every_option() {
    for cmd in COMMANDS {
        let out = mrvis(&[cmd, "--help"]);
        assert_eq!(out.status.code(), Some(0), "{cmd} --help");
        let text = stdout(&out);
        // Every option carries a description: on its line, or (when clap
        // puts help on the next line) on the following indented line.
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if !line.trim_start().starts_with("--") {
                continue;
            }
            let inline = line.split_whitespace().count() >= 3;
            let below = lines
                .get(i + 1)
                .is_some_and(|n| !n.trim().is_empty() && !n.trim_start().starts_with('-'));
            assert!(inline || below, "{cmd}: option without help: {line:?}");
        }
    }
}

#[test]
fn usage_errors_exit_two_with_a_message() {
    let cases: &[&[&str]] = &[
        &[],
        &["frobnicate"],
        &["demo", "--no-such-flag"],
        &["demo", "--leaves", "many"],
        &["compare"],
        &[
            "compare", "--scene", "x.txt", "--quick", "--codecs", "exact",
        ],
        &["choose", "--scene", "x.txt"],
        &["choose", "--scene", "x.txt", "--max-bytes", "lots"],
        &[
            "sweep", "--scene", "x.txt", "--s1", "0,0,1,0", "--s2", "0,1,1,1",
        ],
        &[
            "sweep", "--scene", "x.txt", "--s1", "0,0,1,0", "--s2", "0,1,1,1", "--out", "d",
            "--bound", "best",
        ],
        &["validate", "--scene", "x.txt"],
        &["inspect"],
    ];
    for args in cases {
        let out = mrvis(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "args {args:?}: {}",
            stderr(&out)
        );
        assert!(
            !stderr(&out).is_empty(),
            "a usage message is printed for {args:?}"
        );
    }
}
