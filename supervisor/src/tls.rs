//! HTTPS: the HTTP API over TLS (rustls with the ring provider, the one
//! Zenoh's TLS link uses; TLS 1.3), for a supervisor that serves beyond
//! loopback (`SupervisorConfig::tls`, `--tls-cert`/`--tls-key`).
//!
//! Handshakes run in their own tasks, each bounded by [`HANDSHAKE_TIMEOUT`],
//! so that a client that connects and never speaks holds up nobody else; a
//! connection in its handshake holds a permit of the connection limit like
//! any open connection. A failed handshake (no TLS, an unknown certificate
//! authority on the client's side, a timeout) is logged at debug level and
//! the connection dropped.

use std::io;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use rustls::ServerConfig;
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio_rustls::TlsAcceptor;
use tokio_rustls::server::TlsStream;

use crate::error::SupervisorError;
use crate::listener::{Held, Limited};

/// Longest a TLS handshake may take before the connection is dropped.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);

/// Handshaken connections waiting for the HTTP server to take them.
const READY: usize = 64;

/// The server's certificate chain and private key, PEM files (as
/// `strata deploy init` writes them).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TlsIdentity {
    /// The certificate chain, leaf first (`https.pem`).
    pub cert: PathBuf,
    /// Its private key, PKCS#8, SEC1 or PKCS#1 (`https.key`).
    pub key: PathBuf,
}

impl TlsIdentity {
    /// The rustls server configuration of this identity (no client
    /// certificates: clients authenticate with the bearer token).
    pub fn server_config(&self) -> Result<Arc<ServerConfig>, SupervisorError> {
        let bad = |path: &Path, message: String| SupervisorError::Tls {
            path: path.display().to_string(),
            message,
        };
        let chain = CertificateDer::pem_file_iter(&self.cert)
            .and_then(|certs| certs.collect::<Result<Vec<_>, _>>())
            .map_err(|e| bad(&self.cert, e.to_string()))?;
        if chain.is_empty() {
            return Err(bad(&self.cert, "no certificate in the file".into()));
        }
        let key =
            PrivateKeyDer::from_pem_file(&self.key).map_err(|e| bad(&self.key, e.to_string()))?;
        // rustls 0.23.48 deprecates ring's provider for having no
        // post-quantum key exchange; aws-lc-rs, which has one, is a C build
        // Strata's lean build avoids (Zenoh's TLS link uses ring too).
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let mut config = ServerConfig::builder_with_provider(provider)
            .with_protocol_versions(&[&rustls::version::TLS13])
            .map_err(|e| bad(&self.cert, e.to_string()))?
            .with_no_client_auth()
            .with_single_cert(chain, key)
            .map_err(|e| bad(&self.key, format!("does not go with the certificate: {e}")))?;
        config.alpn_protocols = vec![b"http/1.1".to_vec()];
        Ok(Arc::new(config))
    }
}

/// A listener of TLS connections over a [`Limited`] TCP listener.
pub(crate) struct TlsListener {
    ready: mpsc::Receiver<(TlsStream<Held>, SocketAddr)>,
    local_addr: SocketAddr,
    acceptor: JoinHandle<()>,
}

impl TlsListener {
    /// Accepts on `tcp` and handshakes with `config`, each connection in its
    /// own task.
    pub(crate) fn new(mut tcp: Limited, config: Arc<ServerConfig>) -> io::Result<Self> {
        let local_addr = axum::serve::Listener::local_addr(&tcp)?;
        let tls = TlsAcceptor::from(config);
        let (tx, ready) = mpsc::channel(READY);
        let acceptor = tokio::spawn(async move {
            loop {
                let (held, peer) = axum::serve::Listener::accept(&mut tcp).await;
                let (tls, tx) = (tls.clone(), tx.clone());
                tokio::spawn(async move {
                    match tokio::time::timeout(HANDSHAKE_TIMEOUT, tls.accept(held)).await {
                        Ok(Ok(stream)) => {
                            let _ = tx.send((stream, peer)).await;
                        }
                        Ok(Err(e)) => tracing::debug!(%peer, error = %e, "TLS handshake failed"),
                        Err(_) => tracing::debug!(%peer, "TLS handshake timed out"),
                    }
                });
            }
        });
        Ok(TlsListener {
            ready,
            local_addr,
            acceptor,
        })
    }
}

impl Drop for TlsListener {
    fn drop(&mut self) {
        self.acceptor.abort();
    }
}

impl axum::serve::Listener for TlsListener {
    type Io = TlsStream<Held>;
    type Addr = SocketAddr;

    async fn accept(&mut self) -> (Self::Io, SocketAddr) {
        match self.ready.recv().await {
            Some(ready) => ready,
            // The acceptor task only ends when the listener is dropped.
            None => std::future::pending().await,
        }
    }

    fn local_addr(&self) -> io::Result<SocketAddr> {
        Ok(self.local_addr)
    }
}
