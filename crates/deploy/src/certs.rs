//! The deployment's certificate authority and the certificates it signs
//! (rcgen, ECDSA P-256 keys, PEM).

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose, SanType,
};
use time::{Duration, OffsetDateTime};

use crate::DeployError;
use crate::endpoint::Host;

/// Days a role or router certificate is valid from [`crate::init`].
pub const CERT_VALIDITY_DAYS: i64 = 365;
/// Days the certificate authority is valid from [`crate::init`].
pub const CA_VALIDITY_DAYS: i64 = 3650;
/// The certificate authority's common name.
pub const CA_COMMON_NAME: &str = "Strata deployment CA";
/// The router certificate's common name.
pub const ROUTER_COMMON_NAME: &str = "router";
/// The common name of the supervisor's HTTPS certificate.
pub const HTTPS_COMMON_NAME: &str = "strata-supervisor";
/// Certificates start this long before they are made, for hosts whose
/// clocks run behind.
const BACKDATE: Duration = Duration::hours(1);

/// A certificate and its private key, both PEM.
pub struct Issued {
    /// The certificate.
    pub cert_pem: String,
    /// The private key (PKCS#8).
    pub key_pem: String,
}

/// The certificate authority: its own certificate and what signs the others.
pub struct Authority {
    issuer: Issuer<'static, KeyPair>,
    /// The CA's certificate and key.
    pub issued: Issued,
}

fn failed(what: &str) -> impl FnOnce(rcgen::Error) -> DeployError + '_ {
    move |source| DeployError::Certificate {
        what: what.to_string(),
        source,
    }
}

fn named(common_name: &str) -> DistinguishedName {
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, common_name);
    dn
}

impl Authority {
    /// A new self-signed authority valid [`CA_VALIDITY_DAYS`] from `now`,
    /// which signs end-entity certificates only (path length 0).
    pub fn new(now: OffsetDateTime) -> Result<Authority, DeployError> {
        let key = KeyPair::generate().map_err(failed("CA key"))?;
        let mut params = CertificateParams::default();
        params.distinguished_name = named(CA_COMMON_NAME);
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![
            KeyUsagePurpose::KeyCertSign,
            KeyUsagePurpose::CrlSign,
            KeyUsagePurpose::DigitalSignature,
        ];
        params.not_before = now - BACKDATE;
        params.not_after = now + Duration::days(CA_VALIDITY_DAYS);
        let cert = params.self_signed(&key).map_err(failed("CA certificate"))?;
        let issued = Issued {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        };
        Ok(Authority {
            issuer: Issuer::new(params, key),
            issued,
        })
    }

    /// A client certificate for `common_name` (client authentication).
    pub fn client(&self, common_name: &str, now: OffsetDateTime) -> Result<Issued, DeployError> {
        self.sign(
            common_name,
            Vec::new(),
            &[ExtendedKeyUsagePurpose::ClientAuth],
            now,
        )
    }

    /// The router's certificate: server authentication for `host` (its
    /// subject alternative name), and client authentication for the
    /// router's own connections to other routers.
    pub fn router(&self, host: &Host, now: OffsetDateTime) -> Result<Issued, DeployError> {
        self.sign(
            ROUTER_COMMON_NAME,
            vec![san(host, "router certificate's DNS name")?],
            &[
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ],
            now,
        )
    }

    /// The supervisor's HTTPS certificate: server authentication for
    /// `hosts` (its subject alternative names, at least one).
    pub fn https(&self, hosts: &[Host], now: OffsetDateTime) -> Result<Issued, DeployError> {
        let sans = hosts
            .iter()
            .map(|h| san(h, "HTTPS certificate's DNS name"))
            .collect::<Result<Vec<_>, _>>()?;
        self.sign(
            HTTPS_COMMON_NAME,
            sans,
            &[ExtendedKeyUsagePurpose::ServerAuth],
            now,
        )
    }

    fn sign(
        &self,
        common_name: &str,
        subject_alt_names: Vec<SanType>,
        usages: &[ExtendedKeyUsagePurpose],
        now: OffsetDateTime,
    ) -> Result<Issued, DeployError> {
        let key_what = format!("{common_name} key");
        let key = KeyPair::generate().map_err(failed(&key_what))?;
        let mut params = CertificateParams::default();
        params.distinguished_name = named(common_name);
        params.subject_alt_names = subject_alt_names;
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        params.extended_key_usages = usages.to_vec();
        params.use_authority_key_identifier_extension = true;
        params.not_before = now - BACKDATE;
        params.not_after = now + Duration::days(CERT_VALIDITY_DAYS);
        let cert_what = format!("{common_name} certificate");
        let cert = params
            .signed_by(&key, &self.issuer)
            .map_err(failed(&cert_what))?;
        Ok(Issued {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

/// `host` as a subject alternative name.
fn san(host: &Host, what: &str) -> Result<SanType, DeployError> {
    Ok(match host {
        Host::Ip(ip) => SanType::IpAddress(*ip),
        Host::Dns(name) => SanType::DnsName(name.as_str().try_into().map_err(failed(what))?),
    })
}
