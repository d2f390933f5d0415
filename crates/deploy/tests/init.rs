//! `strata_deploy::init`: the files it writes, their modes, the
//! certificates' chain to the CA, the refusal of a folder in use, and that
//! every configuration opens with Zenoh.

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use strata_deploy::{
    DeployError, Host, InitOptions, Role, RouterEndpoint, init, matrix, policy, robots,
};
use x509_parser::certificate::X509Certificate;
use x509_parser::extensions::GeneralName;
use x509_parser::pem::Pem;

fn options(out: &Path, router: &str, robot_ids: &[&str]) -> InitOptions {
    let ids: Vec<String> = robot_ids.iter().map(|s| s.to_string()).collect();
    InitOptions {
        out: out.to_path_buf(),
        router: RouterEndpoint::parse(router).unwrap(),
        robots: robots(&ids).unwrap(),
        http_hosts: Vec::new(),
        force: false,
    }
}

/// A deployment in a fresh temporary folder (`dir/deploy`).
fn deployed(router: &str, robot_ids: &[&str]) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("deploy");
    init(&options(&out, router, robot_ids)).unwrap();
    (tmp, out)
}

fn stems() -> Vec<&'static str> {
    let mut stems = vec!["router"];
    stems.extend(Role::ALL.map(Role::name));
    stems
}

fn pem(path: &Path) -> Pem {
    let bytes = fs::read(path).unwrap();
    x509_parser::pem::parse_x509_pem(&bytes).unwrap().1
}

fn common_name<'a>(cert: &'a X509Certificate<'a>) -> &'a str {
    cert.subject()
        .iter_common_name()
        .next()
        .and_then(|cn| cn.as_str().ok())
        .unwrap()
}

fn mode(path: &Path) -> u32 {
    fs::metadata(path).unwrap().permissions().mode() & 0o777
}

#[test]
fn init_writes_the_ca_the_router_and_a_certificate_key_and_configuration_per_role() {
    let (_tmp, out) = deployed("tls/127.0.0.1:7447", &[]);
    let mut expected = vec![
        "ca.key".to_string(),
        "ca.pem".to_string(),
        "https.key".to_string(),
        "https.pem".to_string(),
    ];
    for stem in stems() {
        for ext in ["pem", "key", "json5"] {
            expected.push(format!("{stem}.{ext}"));
        }
    }
    expected.sort();
    let mut found: Vec<String> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    assert_eq!(found, expected);
}

#[test]
fn private_keys_are_mode_0600_and_no_other_file_holds_a_key() {
    let (_tmp, out) = deployed("tls/127.0.0.1:7447", &[]);
    for entry in fs::read_dir(&out).unwrap() {
        let path = entry.unwrap().path();
        let private = path.extension().is_some_and(|e| e == "key");
        if private {
            assert_eq!(mode(&path), 0o600, "{}", path.display());
            assert!(
                fs::read_to_string(&path)
                    .unwrap()
                    .contains("BEGIN PRIVATE KEY")
            );
        } else {
            let text = fs::read_to_string(&path).unwrap();
            assert!(!text.contains("PRIVATE KEY"), "{}", path.display());
        }
    }
}

#[test]
fn every_certificate_names_its_role_and_is_signed_by_the_ca() {
    let (_tmp, out) = deployed("tls/127.0.0.1:7447", &[]);
    let ca_pem = pem(&out.join("ca.pem"));
    let ca = ca_pem.parse_x509().unwrap();
    assert!(ca.is_ca());
    assert_eq!(common_name(&ca), strata_deploy::certs::CA_COMMON_NAME);
    ca.verify_signature(None).unwrap();
    let year = 365 * 24 * 3600;
    let ca_life = ca.validity().not_after.timestamp() - ca.validity().not_before.timestamp();
    assert!(ca_life > 9 * year, "{ca_life}");
    for stem in stems() {
        let leaf_pem = pem(&out.join(format!("{stem}.pem")));
        let leaf = leaf_pem.parse_x509().unwrap();
        assert_eq!(common_name(&leaf), stem);
        assert!(!leaf.is_ca(), "{stem}");
        assert_eq!(leaf.issuer(), ca.subject(), "{stem}");
        leaf.verify_signature(Some(ca.public_key()))
            .unwrap_or_else(|e| panic!("{stem} is not signed by the CA: {e}"));
        let eku = leaf.extended_key_usage().unwrap().unwrap().value;
        assert!(eku.client_auth, "{stem}");
        assert_eq!(eku.server_auth, stem == "router", "{stem}");
        let life = leaf.validity().not_after.timestamp() - leaf.validity().not_before.timestamp();
        assert!(life > year && life < year + 2 * 3600, "{stem}: {life}");
    }
}

fn router_names(out: &Path) -> Vec<String> {
    names(&out.join("router.pem"))
}

fn names(path: &Path) -> Vec<String> {
    let cert_pem = pem(path);
    let cert = cert_pem.parse_x509().unwrap();
    let san = cert.subject_alternative_name().unwrap().unwrap().value;
    san.general_names
        .iter()
        .map(|n| match n {
            GeneralName::DNSName(name) => name.to_string(),
            GeneralName::IPAddress(ip) => format!("ip {ip:?}"),
            other => format!("{other:?}"),
        })
        .collect()
}

#[test]
fn the_router_certificate_names_the_router_host_a_dns_name_or_an_ip_address() {
    let (_tmp, out) = deployed("tls/127.0.0.1:7447", &[]);
    assert_eq!(router_names(&out), ["ip [127, 0, 0, 1]"]);
    let (_tmp, out) = deployed("tls/router.lab:7448", &[]);
    assert_eq!(router_names(&out), ["router.lab"]);
    let client = fs::read_to_string(out.join("operator.json5")).unwrap();
    assert!(client.contains("\"tls/router.lab:7448\""), "{client}");
}

#[test]
fn the_https_certificate_is_a_server_certificate_for_the_http_hosts_or_the_routers() {
    let (_tmp, out) = deployed("tls/router.lab:7447", &[]);
    let https = out.join("https.pem");
    assert_eq!(names(&https), ["router.lab"]);
    let cert_pem = pem(&https);
    let cert = cert_pem.parse_x509().unwrap();
    assert_eq!(common_name(&cert), strata_deploy::certs::HTTPS_COMMON_NAME);
    let eku = cert.extended_key_usage().unwrap().unwrap().value;
    assert!(eku.server_auth && !eku.client_auth);
    let ca_pem = pem(&out.join("ca.pem"));
    let ca = ca_pem.parse_x509().unwrap();
    cert.verify_signature(Some(ca.public_key())).unwrap();

    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("deploy");
    let mut opts = options(&out, "tls/127.0.0.1:7447", &[]);
    opts.http_hosts = ["ops.lab", "10.0.0.2", "::1"]
        .map(|h| Host::parse(h).unwrap())
        .to_vec();
    init(&opts).unwrap();
    assert_eq!(
        names(&out.join("https.pem")),
        [
            "ops.lab",
            "ip [10, 0, 0, 2]",
            "ip [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]"
        ]
    );
}

#[test]
fn an_http_host_that_is_no_name_or_address_is_bad_input() {
    for bad in ["", "ops_lab", "-ops.lab", "300.1.1.1"] {
        let err = Host::parse(bad).unwrap_err();
        assert!(err.is_bad_input(), "{bad}");
        assert!(err.to_string().starts_with("--http-host"), "{err}");
    }
}

#[test]
fn a_folder_that_is_not_empty_is_refused_without_force_and_replaced_with_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("deploy");
    fs::create_dir(&out).unwrap();
    init(&options(&out, "tls/127.0.0.1:7447", &[])).unwrap();
    let key = out.join("controller.key");
    let first_key = fs::read_to_string(&key).unwrap();
    fs::set_permissions(&key, fs::Permissions::from_mode(0o644)).unwrap();
    let err = init(&options(&out, "tls/127.0.0.1:7447", &[])).unwrap_err();
    assert!(matches!(err, DeployError::NotEmpty { .. }), "{err}");
    assert!(err.is_bad_input());
    assert!(err.to_string().contains("--force"), "{err}");
    assert_eq!(fs::read_to_string(&key).unwrap(), first_key);
    let mut forced = options(&out, "tls/127.0.0.1:7447", &[]);
    forced.force = true;
    init(&forced).unwrap();
    assert_ne!(fs::read_to_string(&key).unwrap(), first_key);
    assert_eq!(mode(&key), 0o600);
}

#[test]
fn a_file_in_place_of_the_folder_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("deploy");
    fs::write(&out, "not a folder").unwrap();
    let err = init(&options(&out, "tls/127.0.0.1:7447", &[])).unwrap_err();
    assert!(matches!(err, DeployError::NotAFolder { .. }), "{err}");
}

#[test]
fn a_robot_id_that_breaks_the_key_rule_is_refused_naming_it() {
    for bad in ["Jvrc1", "a/b", "*", ""] {
        let err = robots(&[bad.to_string()]).unwrap_err();
        assert!(
            matches!(err, DeployError::InvalidRobot { .. }),
            "{bad}: {err}"
        );
        assert!(err.to_string().contains(&format!("'{bad}'")), "{err}");
    }
    let ids = robots(&["jvrc1".into(), "talos".into(), "jvrc1".into()]).unwrap();
    assert_eq!(
        ids.iter().map(|i| i.as_str()).collect::<Vec<_>>(),
        ["jvrc1", "talos"]
    );
    assert_eq!(robots(&[]).unwrap()[0].as_str(), "jvrc1");
}

fn json(config: &zenoh::Config, key: &str) -> serde_json::Value {
    serde_json::from_str(&config.get_json(key).unwrap()).unwrap()
}

#[test]
fn every_written_configuration_opens_with_zenoh_config_from_file_on_either_link() {
    for link in ["quic", "tls"] {
        configurations_open(link);
    }
}

/// Every file of a deployment over `link` opens with Zenoh and says: mutual
/// TLS with the deployment's certificates, `link` only, scouting off, the
/// router listening and every role a client of it.
fn configurations_open(link: &str) {
    let endpoint = format!("{link}/127.0.0.1:7447");
    let (_tmp, out) = deployed(&endpoint, &["jvrc1", "talos"]);
    for stem in stems() {
        let path = out.join(format!("{stem}.json5"));
        let config =
            zenoh::Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let tls = json(&config, "transport/link/tls");
        assert_eq!(tls["enable_mtls"], true, "{stem}");
        assert_eq!(tls["verify_name_on_connect"], true, "{stem}");
        let ca = tls["root_ca_certificate"].as_str().unwrap();
        assert_eq!(Path::new(ca), out.canonicalize().unwrap().join("ca.pem"));
        let cert = tls["connect_certificate"].as_str().unwrap();
        assert!(
            cert.ends_with(&format!("/{stem}.pem")) && Path::new(cert).is_file(),
            "{cert}"
        );
        assert_eq!(
            json(&config, "transport/link/protocols"),
            serde_json::json!([link])
        );
        assert_eq!(json(&config, "scouting/multicast/enabled"), false, "{stem}");
        assert_eq!(json(&config, "scouting/gossip/enabled"), false, "{stem}");
        let endpoints = serde_json::json!([endpoint]);
        if stem == "router" {
            assert_eq!(json(&config, "mode"), "router");
            assert_eq!(json(&config, "listen/endpoints"), endpoints);
            assert_eq!(tls["listen_certificate"].as_str(), Some(cert));
            assert_eq!(json(&config, "access_control/enabled"), true);
        } else {
            assert_eq!(json(&config, "mode"), "client", "{stem}");
            assert_eq!(json(&config, "connect/endpoints"), endpoints, "{stem}");
            assert_eq!(
                json(&config, "listen/endpoints"),
                serde_json::json!([]),
                "{stem}"
            );
            assert_eq!(json(&config, "access_control/enabled"), false, "{stem}");
        }
    }
}

/// A written `.json5` file as JSON: its comment lines dropped (the rest
/// is plain JSON).
fn written_json(path: &Path) -> serde_json::Value {
    let text = fs::read_to_string(path).unwrap();
    let body: Vec<&str> = text.lines().filter(|l| !l.starts_with("//")).collect();
    serde_json::from_str(&body.join("\n")).unwrap()
}

#[test]
fn the_router_policy_is_the_matrix_for_each_robot_given() {
    let (_tmp, out) = deployed("tls/127.0.0.1:7447", &["jvrc1", "talos"]);
    zenoh::Config::from_file(out.join("router.json5")).unwrap();
    let written = &written_json(&out.join("router.json5"))["access_control"];
    let ids = robots(&["jvrc1".into(), "talos".into()]).unwrap();
    assert_eq!(written, &policy::access_control(&ids));
    let rules = written["rules"].to_string();
    for key in [
        "strata/jvrc1/command",
        "strata/talos/command",
        "strata/talos/primitives/*/goal",
        "strata/*/events",
    ] {
        assert!(rules.contains(&format!("\"{key}\"")), "{key} missing");
    }
}

#[test]
fn the_readme_role_matrix_is_the_code_matrix() {
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let text = fs::read_to_string(readme).unwrap();
    let table = matrix::markdown();
    assert!(
        text.contains(&table),
        "README.md's role matrix differs from strata_deploy::matrix::markdown():\n{table}"
    );
}
