//! Waiting for SIGINT or SIGTERM, the two ways users and supervisors stop a service.

use std::future::Future;

/// Installs the SIGINT and SIGTERM handlers now, and returns what resolves on the first of
/// them: a service that prints "ready" after this cannot be killed by a signal sent on seeing
/// that line, before the handlers exist.
pub fn install() -> impl Future<Output = ()> {
    use tokio::signal::unix::{signal, SignalKind};
    let handlers = (signal(SignalKind::terminate()), signal(SignalKind::interrupt()));
    async move {
        let (Ok(mut term), Ok(mut int)) = handlers else {
            // Without signal handlers the process can still be stopped by default dispositions.
            std::future::pending::<()>().await;
            return;
        };
        tokio::select! {
            _ = term.recv() => tracing::info!(signal = "SIGTERM", "stopping"),
            _ = int.recv() => tracing::info!(signal = "SIGINT", "stopping"),
        }
    }
}
