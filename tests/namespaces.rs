//! Strata across hosts (issue 13, item 6): the robot's computer, the
//! operator's machine and the supervisor's host are network namespaces that
//! this test creates, each joined to a fourth, the router's, by its own veth
//! link; their addresses exist only inside the namespaces, and none has a
//! default route. The router's namespace holds `strata router` and forwards
//! between the links (the operator reaches the supervisor's HTTPS API
//! through it); each node connects to the router's address.
//!
//! - robot: `strata simulator` (the driver) and `strata controller
//!   --backend external` for `jvrc1`, and a second JVRC-1, `jvrc1b`, with its
//!   in-process simulator;
//! - supervisor: `strata supervisor` over HTTPS on its namespace's address;
//! - operator: `strata teleop` with a script, and this test's HTTPS client.
//!
//! The supervisor sees both robots and activates `reach` on both; the
//! operator's teleop moves `jvrc1`'s hand to its target, and `jvrc1b`'s hand
//! stays where it was. Every namespace is deleted at the end (with its
//! links). Skipped, with a message, where network namespaces cannot be made
//! (not root, no `ip`, a container without the capability).

mod deployed;

use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use deployed::{Running, deploy_with, role, strata_in};
use serde_json::{Value, json};
use strata_testkit::net::TIMEOUT;

/// The router's address, on its namespace's loopback.
const ROUTER: &str = "10.77.0.1";
/// The Zenoh port.
const PORT: u16 = 7447;
/// The supervisor's HTTPS port.
const HTTPS: u16 = 8443;

/// `ip <args>`: its error output when it fails.
fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// `ip netns exec <netns> <args>`: its standard output.
fn exec(netns: &str, args: &[&str]) -> String {
    let out = Command::new("ip")
        .args(["netns", "exec", netns])
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{args:?} in {netns}: {out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// One host of the test: its namespace, and its link's subnet (`10.77.<n>.0/24`,
/// the router's side `.1`, the host's `.2`).
#[derive(Clone, Copy)]
enum Host {
    Robot = 1,
    Supervisor = 2,
    Operator = 3,
}

impl Host {
    const ALL: [Host; 3] = [Host::Robot, Host::Supervisor, Host::Operator];

    fn subnet(self) -> u8 {
        self as u8
    }

    /// The host's own address.
    fn address(self) -> String {
        format!("10.77.{}.2", self.subnet())
    }
}

/// The four namespaces, deleted (with their links and anything left in
/// them) when dropped.
struct Network {
    prefix: String,
}

impl Network {
    /// Creates the namespaces and their links; `Err` says why it could not.
    fn create() -> Result<Network, String> {
        let network = Network {
            prefix: format!("st{}", std::process::id() % 100_000),
        };
        ip(&["netns", "add", &network.router()])?;
        for host in Host::ALL {
            ip(&["netns", "add", &network.of(host)])?;
        }
        network.link()?;
        Ok(network)
    }

    fn router(&self) -> String {
        format!("{}-router", self.prefix)
    }

    fn of(&self, host: Host) -> String {
        let name = match host {
            Host::Robot => "robot",
            Host::Supervisor => "supervisor",
            Host::Operator => "operator",
        };
        format!("{}-{name}", self.prefix)
    }

    /// A veth pair per host, the host's end in its namespace, the other in
    /// the router's; addresses, a route to `10.77.0.0/16` through the
    /// router (no default route), forwarding in the router's namespace.
    fn link(&self) -> Result<(), String> {
        let router = self.router();
        let in_ns = |ns: &str, args: &[&str]| {
            let mut all = vec!["-n", ns];
            all.extend_from_slice(args);
            ip(&all)
        };
        in_ns(&router, &["link", "set", "lo", "up"])?;
        in_ns(
            &router,
            &["addr", "add", &format!("{ROUTER}/32"), "dev", "lo"],
        )?;
        for host in Host::ALL {
            let ns = self.of(host);
            let (outer, inner) = (
                format!("{}r{}", self.prefix, host.subnet()),
                format!("{}h{}", self.prefix, host.subnet()),
            );
            ip(&[
                "link", "add", &outer, "netns", &router, "type", "veth", "peer", "name", &inner,
                "netns", &ns,
            ])?;
            let subnet = host.subnet();
            in_ns(
                &router,
                &[
                    "addr",
                    "add",
                    &format!("10.77.{subnet}.1/24"),
                    "dev",
                    &outer,
                ],
            )?;
            in_ns(&router, &["link", "set", &outer, "up"])?;
            in_ns(
                &ns,
                &[
                    "addr",
                    "add",
                    &format!("{}/24", host.address()),
                    "dev",
                    &inner,
                ],
            )?;
            in_ns(&ns, &["link", "set", &inner, "up"])?;
            in_ns(&ns, &["link", "set", "lo", "up"])?;
            in_ns(
                &ns,
                &[
                    "route",
                    "add",
                    "10.77.0.0/16",
                    "via",
                    &format!("10.77.{subnet}.1"),
                ],
            )?;
        }
        let forward = Command::new("ip")
            .args(["netns", "exec", &router, "sh", "-c"])
            .arg("echo 1 > /proc/sys/net/ipv4/ip_forward")
            .status()
            .map_err(|e| format!("ip netns exec: {e}"))?;
        forward
            .success()
            .then_some(())
            .ok_or_else(|| "turning forwarding on in the router's namespace failed".into())
    }

    /// Every namespace of the test.
    fn all(&self) -> Vec<String> {
        let mut all = vec![self.router()];
        all.extend(Host::ALL.map(|h| self.of(h)));
        all
    }
}

impl Drop for Network {
    fn drop(&mut self) {
        for ns in self.all() {
            let _ = ip(&["netns", "del", &ns]);
        }
    }
}

/// A TCP connection from inside namespace `netns` to `address:port` (a
/// thread enters the namespace, connects, and hands the socket back: a
/// socket stays in the namespace it was made in).
async fn connect_from(
    netns: &str,
    address: &str,
    port: u16,
) -> std::io::Result<tokio::net::TcpStream> {
    let (netns, address) = (netns.to_string(), address.to_string());
    let stream = std::thread::spawn(move || -> std::io::Result<std::net::TcpStream> {
        let file = std::fs::File::open(format!("/var/run/netns/{netns}"))?;
        // SAFETY: setns on a namespace file this thread opened; it changes
        // only this thread's network namespace, and the thread ends here.
        if unsafe { libc::setns(file.as_raw_fd(), libc::CLONE_NEWNET) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        std::net::TcpStream::connect_timeout(
            &format!("{address}:{port}").parse().unwrap(),
            Duration::from_secs(2),
        )
    })
    .join()
    .unwrap()?;
    stream.set_nonblocking(true)?;
    tokio::net::TcpStream::from_std(stream)
}

/// The operator's HTTPS client of the supervisor.
struct Operator<'a> {
    netns: String,
    ca: &'a Path,
}

impl Operator<'_> {
    /// `method path` with `body`: the status and the JSON body (`Null` when
    /// it is not JSON), or an error while the supervisor does not answer.
    async fn call(
        &self,
        method: &str,
        path: &str,
        body: Option<&Value>,
    ) -> std::io::Result<(u16, Value)> {
        let address = Host::Supervisor.address();
        let tcp = connect_from(&self.netns, &address, HTTPS).await?;
        let body = body.map(Value::to_string);
        let response =
            deployed::https(tcp, &address, self.ca, method, path, body.as_deref()).await?;
        let status = response
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        let json = response
            .split_once("\r\n\r\n")
            .and_then(|(_, b)| serde_json::from_str(b).ok())
            .unwrap_or(Value::Null);
        Ok((status, json))
    }

    /// `GET path`, retried until `want` accepts the body; panics with the
    /// last answer when it does not within the tests' timeout.
    async fn until(&self, path: &str, want: impl Fn(&Value) -> bool) -> Value {
        let deadline = tokio::time::Instant::now() + TIMEOUT;
        loop {
            let answer = self.call("GET", path, None).await;
            if let Ok((200, body)) = &answer
                && want(body)
            {
                return body.clone();
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "GET {path}: the last answer was {answer:?}"
            );
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    }

    /// `PUT path` with `reach`, until it is accepted. Right after the
    /// supervisor has seen a controller's token, two things can still
    /// happen through the router when everything starts at once: the
    /// supervisor's session may not know the controller's queryables yet
    /// (the query ends unanswered, a 504), or it may see the token
    /// withdrawn and declared again (a 503 until it asks who is alive, at
    /// most 2 s later). Each retry is counted on standard error.
    async fn activate(&self, path: &str) {
        let reach = json!({ "name": "reach" });
        let deadline = tokio::time::Instant::now() + TIMEOUT;
        loop {
            match self.call("PUT", path, Some(&reach)).await {
                Ok((200, _)) => return,
                Ok((status @ (503 | 504), body)) if tokio::time::Instant::now() < deadline => {
                    eprintln!("retrying PUT {path}: {status} {}", body["detail"]);
                    tokio::time::sleep(Duration::from_millis(200)).await;
                }
                other => panic!("PUT {path}: {other:?}"),
            }
        }
    }

    /// The right hand's position on `robot`, once its state has three rows.
    async fn hand(&self, robot: &str) -> [f64; 3] {
        let path = format!("/v1/robots/{robot}/primitives");
        let body = self.until(&path, |b| right_hand(b).is_some()).await;
        right_hand(&body).unwrap()
    }
}

fn right_hand(primitives: &Value) -> Option<[f64; 3]> {
    let hand = primitives
        .as_array()?
        .iter()
        .find(|p| p["info"]["name"] == "right_hand")?;
    let p = hand["state"]["position"].as_array()?;
    (p.len() == 3).then(|| [0, 1, 2].map(|i| p[i].as_f64().unwrap_or(f64::NAN)))
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The folder of the processes' logs, printed when the test fails.
struct Logs(PathBuf);

impl Logs {
    fn of(&self, name: &str) -> PathBuf {
        self.0.join(format!("{name}.log"))
    }
}

impl Drop for Logs {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            return;
        }
        for entry in std::fs::read_dir(&self.0).into_iter().flatten().flatten() {
            let text = std::fs::read_to_string(entry.path()).unwrap_or_default();
            eprintln!("--- {}:\n{text}", entry.path().display());
        }
    }
}

/// A folder of robots in `dir`: the shipped JVRC-1 as `jvrc1` and as
/// `jvrc1b` (the same files under a second id).
fn two_jvrc1s(dir: &Path) -> PathBuf {
    let robots = dir.join("robots");
    let from = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/jvrc1");
    let collision = std::fs::read_to_string(from.join("collision.json")).unwrap();
    for id in ["jvrc1", "jvrc1b"] {
        let to = robots.join(id);
        std::fs::create_dir_all(to.join("behaviours")).unwrap();
        std::fs::copy(from.join("jvrc1.urdf"), to.join(format!("{id}.urdf"))).unwrap();
        let named = collision.replacen("\"robot\": \"jvrc1\"", &format!("\"robot\": \"{id}\""), 1);
        std::fs::write(to.join("collision.json"), named).unwrap();
        for entry in std::fs::read_dir(from.join("behaviours")).unwrap() {
            let path = entry.unwrap().path();
            std::fs::copy(&path, to.join("behaviours").join(path.file_name().unwrap())).unwrap();
        }
    }
    robots
}

/// The deployment in `d/deploy` (both robots, HTTPS on the supervisor's
/// address) and every process but the operator's, each in its host's
/// namespace, logging to `logs`: the deployment's folder and the processes.
async fn start_hosts(network: &Network, d: &Path, logs: &Logs) -> (PathBuf, Vec<Running>) {
    let robots = two_jvrc1s(d).display().to_string();
    let out = d.join("deploy");
    let router_endpoint = format!("quic/{ROUTER}:{PORT}");
    let supervisor_address = Host::Supervisor.address();
    deploy_with(
        &out,
        &[
            "--router",
            &router_endpoint,
            "--robot",
            "jvrc1",
            "--robot",
            "jvrc1b",
            "--http-host",
            &supervisor_address,
        ],
    );
    let mut running: Vec<Running> = Vec::new();
    running.push(strata_in(
        &network.router(),
        &["router", "--config", &role(&out, "router")],
        d,
        &logs.of("router"),
    ));
    // A node started before the router listens gives up.
    deployed::until_listening(&logs.of("router")).await;
    let robot = network.of(Host::Robot);
    let (driver, controller) = (role(&out, "driver"), role(&out, "controller"));
    running.push(strata_in(
        &robot,
        &["simulator", "--robots", &robots, "--zenoh-config", &driver],
        d,
        &logs.of("simulator"),
    ));
    let controller_of = |id: &'static str, backend: &'static str| {
        let args = [
            "controller",
            "--robots",
            &robots,
            "--robot",
            id,
            "--backend",
            backend,
            "--zenoh-config",
            &controller,
        ];
        strata_in(&robot, &args, d, &logs.of(&format!("controller-{id}")))
    };
    running.push(controller_of("jvrc1", "external"));
    running.push(controller_of("jvrc1b", "sim"));
    let http = format!("{supervisor_address}:{HTTPS}");
    let supervisor_config = role(&out, "supervisor");
    let supervisor_args = [
        "supervisor",
        "--robots",
        &robots,
        "--http",
        &http,
        "--zenoh-config",
        &supervisor_config,
    ];
    running.push(strata_in(
        &network.of(Host::Supervisor),
        &supervisor_args,
        d,
        &logs.of("supervisor"),
    ));

    (out, running)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn controller_supervisor_and_operator_on_three_hosts_through_a_router_on_a_fourth() {
    let network = match Network::create() {
        Ok(network) => network,
        Err(why) => {
            eprintln!("skipped: network namespaces cannot be made here ({why})");
            return;
        }
    };
    for ns in network.all() {
        let routes = exec(&ns, &["ip", "route", "show", "default"]);
        assert!(
            routes.trim().is_empty(),
            "{ns} has a default route: {routes}"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let logs = Logs(d.join("logs"));
    std::fs::create_dir_all(&logs.0).unwrap();
    let (out, mut running) = start_hosts(&network, d, &logs).await;
    let ca = out.join("ca.pem");
    let operator = Operator {
        netns: network.of(Host::Operator),
        ca: &ca,
    };
    let alive = |robots: &Value, id: &str| {
        robots
            .as_array()
            .is_some_and(|a| a.iter().any(|r| r["id"] == id && r["alive"] == true))
    };
    operator
        .until("/v1/robots", |r| alive(r, "jvrc1") && alive(r, "jvrc1b"))
        .await;
    for id in ["jvrc1", "jvrc1b"] {
        let path = format!("/v1/robots/{id}/behaviour");
        operator.activate(&path).await;
    }
    operator
        .until("/v1/robots", |r| {
            r.as_array().is_some_and(|a| {
                a.iter()
                    .filter(|r| r["active_behaviour"] == "reach")
                    .count()
                    == 2
            })
        })
        .await;
    let (start, other) = (operator.hand("jvrc1").await, operator.hand("jvrc1b").await);
    let target = [start[0] + 0.03, start[1], start[2] + 0.03];
    let script = d.join("teleop.json");
    std::fs::write(
        &script,
        json!({ "waypoints": [{ "position": target, "hold": 60.0 }] }).to_string(),
    )
    .unwrap();
    let operator_config = role(&out, "operator");
    let script = script.display().to_string();
    let teleop = [
        "teleop",
        "--robot",
        "jvrc1",
        "--script",
        &script,
        "--zenoh-config",
        &operator_config,
    ];
    running.push(strata_in(&operator.netns, &teleop, d, &logs.of("teleop")));
    let deadline = tokio::time::Instant::now() + TIMEOUT;
    let reached = loop {
        let hand = operator.hand("jvrc1").await;
        if distance(&hand, &target) < 0.005 {
            break hand;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the hand is {:.4} m from the teleop target, {:.4} m from where it started",
            distance(&hand, &target),
            distance(&hand, &start)
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    let still = operator.hand("jvrc1b").await;
    assert!(
        distance(&still, &other) < 0.005,
        "jvrc1b's hand moved {:.4} m",
        distance(&still, &other)
    );
    eprintln!(
        "jvrc1's hand within {:.1} mm of the teleop target; jvrc1b's moved {:.1} mm",
        distance(&reached, &target) * 1e3,
        distance(&still, &other) * 1e3
    );
    drop(running);
}
