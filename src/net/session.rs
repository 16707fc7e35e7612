//! Zenoh session configuration from the flags Zenoh users know (`-e/--connect`,
//! `-l/--listen`, `-c/--config`, `--no-multicast-scouting`, `--cfg KEY:VALUE`), plus the
//! project's `--site`.

use std::path::PathBuf;

use anyhow::{anyhow, Context};
use protocol::keys::Site;
use zenoh::config::{Config, WhatAmI};

/// The key of Zenoh's switch for batching small messages.
const BATCHING: &str = "transport/link/tx/queue/batching/enabled";

/// Network flags shared by every networked command.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct NetArgs {
    /// Endpoint of a router to connect to (e.g. `tcp/127.0.0.1:7447`); repeatable. With one, the
    /// process runs in client mode.
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on; repeatable.
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A Zenoh JSON5 configuration file (TLS, credentials, lease, ...); flags override it.
    #[arg(short = 'c', long = "config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Disable multicast scouting (always do so for tests on one host).
    #[arg(long)]
    pub no_multicast_scouting: bool,
    /// A Zenoh configuration override, `KEY:VALUE` with VALUE in JSON5; repeatable.
    #[arg(long = "cfg", value_name = "KEY:VALUE")]
    pub cfg: Vec<String>,
    /// The site name: every key of this deployment lives under `perimeter/{site}/`.
    #[arg(long, default_value = "default")]
    pub site: String,
}

impl NetArgs {
    /// The validated site.
    pub fn site(&self) -> anyhow::Result<Site> {
        Site::new(&self.site).map_err(|err| anyhow!("--site: {err}"))
    }

    /// The Zenoh configuration these flags describe. `mode` is the process's role when the
    /// config file does not set one: `Client` for processes that connect to a router.
    pub fn zenoh_config(&self, default_mode: WhatAmI) -> anyhow::Result<Config> {
        let mut config = match &self.config {
            Some(path) => Config::from_file(path)
                .map_err(|err| anyhow!("--config {}: {}", path.display(), file_error(&err.to_string())))?,
            None => Config::default(),
        };
        let file_sets_mode = self.config.is_some() && config.get_json("mode").is_ok_and(|m| m != "null");
        let mode = if default_mode == WhatAmI::Router {
            WhatAmI::Router
        } else if !self.connect.is_empty() {
            WhatAmI::Client
        } else {
            default_mode
        };
        if !file_sets_mode || default_mode == WhatAmI::Router {
            insert(&mut config, "mode", &format!("\"{mode}\""))?;
        }
        if !self.connect.is_empty() {
            insert(&mut config, "connect/endpoints", &json_list(&self.connect))
                .context("--connect: not a valid endpoint list")?;
        }
        if !self.listen.is_empty() {
            insert(&mut config, "listen/endpoints", &json_list(&self.listen))
                .context("--listen: not a valid endpoint list")?;
        }
        if self.no_multicast_scouting {
            insert(&mut config, "scouting/multicast/enabled", "false")?;
        }
        for item in &self.cfg {
            let (key, value) =
                item.split_once(':').ok_or_else(|| anyhow!("--cfg {item}: expected KEY:VALUE"))?;
            insert(&mut config, key.trim_start_matches('/'), value)
                .with_context(|| format!("--cfg {item}"))?;
        }
        Ok(config)
    }

    /// Whether the configuration these flags describe turns Zenoh's batching off
    /// (`transport/link/tx/queue/batching/enabled: false`), which one Zenoh worker a process
    /// cannot run with ([`super::threads`]). A configuration that does not build is not
    /// checked here: opening the session reports it.
    pub fn turns_batching_off(&self) -> bool {
        self.zenoh_config(WhatAmI::Client)
            .is_ok_and(|config| config.get_json(BATCHING).is_ok_and(|value| value.trim() == "false"))
    }

    /// Opens a session in the given role. When it cannot, the error says why: what Zenoh
    /// warned of while trying ([`super::open_warnings`]).
    pub async fn open(&self, default_mode: WhatAmI) -> anyhow::Result<zenoh::Session> {
        let config = self.zenoh_config(default_mode)?;
        let held = super::open_warnings::hold();
        let opened = zenoh::open(config).await;
        let warnings: Vec<String> = held.release().iter().map(|w| one_line(w)).collect();
        match opened {
            Ok(session) => {
                for warning in &warnings {
                    tracing::warn!("while opening the session: {warning}");
                }
                Ok(session)
            }
            Err(err) => Err(anyhow!(
                "cannot open a Zenoh session: {}",
                with_causes(&one_line(&err.to_string()), &warnings)
            )),
        }
    }
}

/// `error`, followed by the warnings that say more than it does, in brackets.
fn with_causes(error: &str, warnings: &[String]) -> String {
    let trimmed = |text: &str| text.trim_end_matches(['!', '.', ' ']).to_string();
    let error_text = trimmed(error);
    let mut causes: Vec<String> = Vec::new();
    for warning in warnings.iter().map(|w| trimmed(w)) {
        if !error_text.contains(&warning) && !warning.contains(&error_text) && !causes.contains(&warning) {
            causes.push(warning);
        }
    }
    match causes.is_empty() {
        true => error.to_string(),
        false => format!("{error} ({})", causes.join("; ")),
    }
}

fn insert(config: &mut Config, key: &str, value: &str) -> anyhow::Result<()> {
    config
        .insert_json5(key, value)
        .map_err(|err| anyhow!("{key} = {value}: {}", parser_message(&err.to_string())))
}

/// Zenoh reports a value its configuration refuses by the debug form of its parser's error,
/// `Json5Err(Message { msg: "…", location: … })`: the message inside is what the user needs.
fn parser_message(text: &str) -> String {
    one_line(&parsed(text).map_or_else(|| text.to_string(), |(message, _)| message))
}

/// An error in a configuration file: the parser's message, after the line and column it names.
fn file_error(text: &str) -> String {
    match parsed(text) {
        Some((message, Some((line, column)))) => {
            format!("line {line}, column {column}: {}", one_line(&message))
        }
        Some((message, None)) => one_line(&message),
        None => syntax_error(text).unwrap_or_else(|| one_line(text)),
    }
}

/// A syntax error drawn the way the JSON5 parser draws it, `--> L:C`, the line, a caret, and
/// `= what was expected`, as one line.
fn syntax_error(text: &str) -> Option<String> {
    let (_, rest) = text.split_once("--> ")?;
    let (line, rest) = rest.split_once(':')?;
    let column: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let (_, expected) = rest.rsplit_once("= ")?;
    Some(format!("line {line}, column {column}: {}", one_line(expected)))
}

/// The message and the `(line, column)` of the debug form `Message { msg: "…", location:
/// Some(Location { line: L, column: C }) }`, when `text` holds one.
fn parsed(text: &str) -> Option<(String, Option<(u32, u32)>)> {
    let (_, rest) = text.split_once("msg: \"")?;
    let (message, location) = rest.rsplit_once("\", location:")?;
    let number = |key: &str| -> Option<u32> {
        let digits = location.split_once(key)?.1.trim_start();
        digits[..digits.find(|c: char| !c.is_ascii_digit())?].parse().ok()
    };
    let at = number("line:").zip(number("column:"));
    Some((message.replace("\\\"", "\"").replace("\\\\", "\\"), at))
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("{e:?}")).collect();
    format!("[{}]", quoted.join(","))
}

/// Zenoh's errors can span lines; the command line reports one. Zenoh also ends each error it
/// wraps with the place in its own source that raised it (` at /…/unicast.rs:343.`), which
/// says nothing to the user: those are left out, and the brackets they closed kept.
pub fn one_line(text: &str) -> String {
    let mut words: Vec<String> = Vec::new();
    let mut tokens = text.split_whitespace().peekable();
    while let Some(token) = tokens.next() {
        let closes = if token == "at" { tokens.peek().and_then(|next| source_location(next)) } else { None };
        match closes {
            Some(brackets) => {
                tokens.next();
                if let Some(last) = words.last_mut() {
                    last.push_str(&"]".repeat(brackets));
                }
            }
            None => words.push(token.to_string()),
        }
    }
    words.join(" ")
}

/// For a word `FILE.rs:LINE` followed by nothing but `.` and `]`, how many `]` it closes.
fn source_location(word: &str) -> Option<usize> {
    let end = word.trim_end_matches(['.', ']']);
    let (file, line) = end.rsplit_once(':')?;
    let is_location = file.ends_with(".rs") && !line.is_empty() && line.bytes().all(|b| b.is_ascii_digit());
    is_location.then(|| word[end.len()..].matches(']').count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_become_config() {
        let args = NetArgs {
            connect: vec!["tcp/127.0.0.1:7447".into()],
            no_multicast_scouting: true,
            cfg: vec!["transport/link/tx/lease:1000".into()],
            site: "lab".into(),
            ..NetArgs::default()
        };
        let config = args.zenoh_config(WhatAmI::Peer).unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"client\"");
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(config.get_json("transport/link/tx/lease").unwrap(), "1000");
        assert!(config.get_json("connect/endpoints").unwrap().contains("127.0.0.1:7447"));
    }

    /// Batching is off only where a flag or the file says so; a configuration that does not
    /// build is left to the session's opening to report.
    #[test]
    fn batching_is_off_only_where_the_configuration_says_so() {
        let with =
            |cfg: &[&str]| NetArgs { cfg: cfg.iter().map(|c| c.to_string()).collect(), ..NetArgs::default() };
        assert!(with(&["transport/link/tx/queue/batching/enabled:false"]).turns_batching_off());
        assert!(with(&["/transport/link/tx/queue/batching/enabled: false"]).turns_batching_off());
        assert!(!with(&[]).turns_batching_off());
        assert!(!with(&["transport/link/tx/queue/batching/enabled:true"]).turns_batching_off());
        assert!(!with(&["transport/link/tx/queue/batching/enabled:maybe"]).turns_batching_off());
    }

    #[test]
    fn zenoh_errors_lose_their_source_locations() {
        let zenoh = "Can not create a new TCP listener bound to tcp/1.2.3.4:80: [1.2.3.4:80: Cannot \
            assign requested address (os error 99) at /root/.cargo/registry/src/x/zenoh-link-commons-1.10.2/src/tcp.rs:61.] \
            at /root/.cargo/registry/src/x/zenoh-link-tcp-1.10.2/src/unicast.rs:338.";
        assert_eq!(
            one_line(zenoh),
            "Can not create a new TCP listener bound to tcp/1.2.3.4:80: [1.2.3.4:80: Cannot assign \
             requested address (os error 99)]"
        );
        assert_eq!(one_line("meet at\n noon"), "meet at noon", "only a source location is dropped");
    }

    #[test]
    fn a_refused_value_says_why_without_the_parsers_debug_form() {
        let endpoint = NetArgs { listen: vec!["foo".into()], ..NetArgs::default() };
        let err = format!("{:#}", endpoint.zenoh_config(WhatAmI::Router).unwrap_err());
        assert!(
            err.ends_with("Endpoints must be of the form <protocol>/<address>[?<metadata>][#<config>]: foo"),
            "{err}"
        );
        let mode = NetArgs { cfg: vec!["mode:\"bogus\"".into()], ..NetArgs::default() };
        let err = format!("{:#}", mode.zenoh_config(WhatAmI::Peer).unwrap_err());
        assert!(
            err.ends_with(
                "mode = \"bogus\": unknown variant `bogus`, expected one of `router`, `peer`, `client`"
            ),
            "{err}"
        );
        assert_eq!(parser_message("plain \n text"), "plain text", "any other text is kept");
    }

    #[test]
    fn a_refused_file_says_where() {
        let dir = std::env::temp_dir().join(format!("perimeter-session-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.json5");
        std::fs::write(&path, "{\n  mode: \"bogus\" }\n").unwrap();
        let args = NetArgs { config: Some(path.clone()), ..NetArgs::default() };
        let err = format!("{:#}", args.zenoh_config(WhatAmI::Peer).unwrap_err());
        std::fs::remove_dir_all(&dir).unwrap();
        let expected =
            "line 2, column 9: unknown variant `bogus`, expected one of `router`, `peer`, `client`";
        assert_eq!(err, format!("--config {}: {expected}", path.display()));
        let drawn = " --> 2:1\n  |\n2 | \n  | ^---\n  |\n  = expected array, boolean, null, number, object, or string";
        assert_eq!(
            file_error(drawn),
            "line 2, column 1: expected array, boolean, null, number, object, or string"
        );
    }

    #[test]
    fn a_failed_open_adds_the_warnings_that_say_more() {
        let error = "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!";
        let warnings = [
            "Unable to connect to tcp/127.0.0.1:1! [127.0.0.1:1: Connection refused (os error 111)]"
                .to_string(),
            "Unable to connect to any of [Single(tcp/127.0.0.1:1)]!".to_string(),
            "Unable to connect to tcp/127.0.0.1:1! [127.0.0.1:1: Connection refused (os error 111)]"
                .to_string(),
        ];
        assert_eq!(
            with_causes(error, &warnings),
            format!("{error} (Unable to connect to tcp/127.0.0.1:1! [127.0.0.1:1: Connection refused (os error 111)])")
        );
        assert_eq!(with_causes(error, &[]), error, "nothing to add");
    }

    #[test]
    fn bad_flags_are_one_line_errors() {
        let args = NetArgs { cfg: vec!["nocolon".into()], ..NetArgs::default() };
        let err = args.zenoh_config(WhatAmI::Peer).unwrap_err().to_string();
        assert!(err.contains("KEY:VALUE"), "{err}");
        let args = NetArgs { site: "a/b".into(), ..NetArgs::default() };
        assert!(args.site().is_err());
    }
}
