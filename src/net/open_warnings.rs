//! Why a Zenoh session could not open is said only in the warnings Zenoh logs while it opens
//! (`Unable to connect to tcp/…: Connection refused`); the error it returns says only that it
//! failed. So while a session opens, Zenoh's warnings are held back instead of printed: when the
//! open fails their causes join the command's one-line error, and when it succeeds they are
//! logged after all.
//!
//! [`holder`] is the [`Layer`] that keeps them, [`NotHeld`] the filter that keeps them from the
//! log's printer meanwhile, and [`hold`] starts holding until its guard is released. The holder
//! has a filter of its own, so it keeps them whatever `RUST_LOG` lets the printer print: with
//! `RUST_LOG=error` the error still says why.

use std::sync::Mutex;

use tracing::field::{Field, Visit};
use tracing::level_filters::LevelFilter;
use tracing::subscriber::Interest;
use tracing::{Event, Level, Metadata, Subscriber};
use tracing_subscriber::filter::filter_fn;
use tracing_subscriber::layer::{Context, Filter, Layer};
use tracing_subscriber::registry::LookupSpan;

/// The warnings held while a session opens; `None` when no session is opening.
static HELD: Mutex<Option<Vec<String>>> = Mutex::new(None);

/// Whether an event is one of Zenoh's warnings, which are held while a session opens.
fn is_zenoh_warning(metadata: &Metadata<'_>) -> bool {
    *metadata.level() == Level::WARN && metadata.target().starts_with("zenoh")
}

fn holding() -> bool {
    HELD.lock().map(|held| held.is_some()).unwrap_or(false)
}

/// Starts holding Zenoh's warnings; [`Held::release`] stops and gives them back.
pub fn hold() -> Held {
    if let Ok(mut held) = HELD.lock() {
        *held = Some(Vec::new());
    }
    Held
}

/// Stops holding; what was held, oldest first.
fn stop_holding() -> Vec<String> {
    HELD.lock().ok().and_then(|mut held| held.take()).unwrap_or_default()
}

/// Holding in progress; dropped, it stops holding.
pub struct Held;

impl Held {
    /// Stops holding; the warnings held, oldest first.
    pub fn release(self) -> Vec<String> {
        stop_holding()
    }
}

impl Drop for Held {
    fn drop(&mut self) {
        stop_holding();
    }
}

/// The layer that keeps Zenoh's warnings while holding, and sees no other event.
pub fn holder<S>() -> impl Layer<S>
where
    S: Subscriber + for<'a> LookupSpan<'a>,
{
    Holder.with_filter(filter_fn(is_zenoh_warning).with_max_level_hint(LevelFilter::WARN))
}

/// What [`holder`] filters.
struct Holder;

impl<S: Subscriber> Layer<S> for Holder {
    fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
        // Only Zenoh's warnings reach it: `holder` filters the rest.
        let mut message = Message(String::new());
        event.record(&mut message);
        if let Ok(Some(held)) = HELD.lock().as_deref_mut() {
            held.push(message.0);
        }
    }
}

/// The filter of the log's printer: everything but Zenoh's warnings while they are held.
pub struct NotHeld;

impl<S> Filter<S> for NotHeld {
    fn enabled(&self, metadata: &Metadata<'_>, _: &Context<'_, S>) -> bool {
        !(is_zenoh_warning(metadata) && holding())
    }

    fn callsite_enabled(&self, metadata: &'static Metadata<'static>) -> Interest {
        // Zenoh's warnings are printed or not depending on the moment: ask each time.
        if is_zenoh_warning(metadata) {
            Interest::sometimes()
        } else {
            Interest::always()
        }
    }
}

/// The `message` field of an event.
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}
