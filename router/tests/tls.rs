//! The router and a client configured only through zenoh JSON5 files (`--zenoh-config`):
//! TLS with the project's test CA (`scripts/make-certs.sh`) and user/password
//! authentication. A client with the CA and the right password talks through the router;
//! one whose CA the router's certificate does not chain to, or with a wrong password,
//! cannot connect. The router is the real binary; every wait is bounded.

use protocol::session::{ZenohConfig, layered, open_config};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::Wait;

const T: Duration = Duration::from_secs(20);

mod common;
use common::Router;

fn certs(dir: &Path) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/make-certs.sh");
    let ok = Command::new("bash")
        .arg(script)
        .arg(dir)
        .stdout(Stdio::null())
        .status()
        .expect("make-certs runs");
    assert!(ok.success(), "make-certs failed");
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn write(path: &Path, text: &str) -> String {
    std::fs::write(path, text).unwrap();
    path.display().to_string()
}

/// A client session from a zenoh file alone, as every process opens one.
fn client(file: &str) -> Result<zenoh::Session, String> {
    let named = ZenohConfig {
        config_file: Some(file.to_string()),
        ..ZenohConfig::default()
    };
    layered(&ZenohConfig::client(&[]), &named).and_then(open_config)
}

fn client_file(dir: &Path, name: &str, port: u16, ca: &Path, user: &str, pw: &str) -> String {
    write(
        &dir.join(name),
        &format!(
            r#"{{
  connect: {{ endpoints: ["tls/localhost:{port}"], timeout_ms: 3000 }},
  transport: {{
    link: {{ tls: {{ root_ca_certificate: "{ca}" }} }},
    auth: {{ usrpwd: {{ user: "{user}", password: "{pw}" }} }},
  }},
}}"#,
            ca = ca.display()
        ),
    )
}

#[test]
fn tls_and_passwords_from_zenoh_files_admit_only_the_right_clients() {
    let dir = std::env::temp_dir().join(format!("router-tls-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (good, other) = (dir.join("certs"), dir.join("other-ca"));
    certs(&good);
    certs(&other);
    let port = free_port();
    let users = write(&dir.join("users.txt"), "operator:s3cret\n");
    let router_file = write(
        &dir.join("router.json5"),
        &format!(
            r#"{{
  listen: {{ endpoints: ["tls/localhost:{port}"] }},
  transport: {{
    link: {{ tls: {{ listen_private_key: "{k}", listen_certificate: "{c}" }} }},
    auth: {{ usrpwd: {{ dictionary_file: "{users}" }} }},
  }},
}}"#,
            k = good.join("router.key").display(),
            c = good.join("router.crt").display(),
        ),
    );
    let _router = Router(
        Command::new(env!("CARGO_BIN_EXE_router"))
            .args(["--zenoh-config", &router_file, "--id", "tls-test"])
            .stderr(Stdio::null())
            .spawn()
            .expect("the router starts"),
    );
    let ca = good.join("ca.crt");
    let ok = client_file(&dir, "ok.json5", port, &ca, "operator", "s3cret");
    // The router may still be starting: the client's own connect retries wait for it.
    let a = client(&ok).expect("a client with the CA and the password connects");
    let b = client(&ok).expect("a second one too");
    let sub = b.declare_subscriber("tls-test/hello").wait().unwrap();
    let publisher = a.declare_publisher("tls-test/hello").wait().unwrap();
    let t0 = Instant::now();
    loop {
        publisher.put("hi").wait().unwrap();
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(100)) {
            assert_eq!(s.payload().try_to_string().unwrap(), "hi");
            break;
        }
        assert!(t0.elapsed() < T, "no message through the TLS router");
    }
    let untrusted = client_file(
        &dir,
        "untrusted.json5",
        port,
        &other.join("ca.crt"),
        "operator",
        "s3cret",
    );
    assert!(
        client(&untrusted).is_err(),
        "a client trusting another CA connected"
    );
    let wrong = client_file(&dir, "wrong.json5", port, &ca, "operator", "guess");
    assert!(
        client(&wrong).is_err(),
        "a client with a wrong password connected"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fake router on the client's endpoint, a zenoh router in this process listening with
/// `name`'s key and certificate from `certs` (mutual TLS, the CA of `certs`).
fn fake_router(certs: &Path, name: &str, port: u16) -> Result<zenoh::Session, String> {
    let file = write(
        &certs.join(format!("fake-{name}.json5")),
        &format!(
            r#"{{
  listen: {{ endpoints: ["tls/localhost:{port}"] }},
  transport: {{ link: {{ tls: {{
    root_ca_certificate: "{ca}", listen_private_key: "{k}", listen_certificate: "{c}",
    enable_mtls: true,
  }} }} }},
}}"#,
            ca = certs.join("ca.crt").display(),
            k = certs.join(format!("{name}.key")).display(),
            c = certs.join(format!("{name}.crt")).display(),
        ),
    );
    let named = ZenohConfig {
        config_file: Some(file),
        ..ZenohConfig::default()
    };
    layered(&ZenohConfig::router_defaults(), &named).and_then(open_config)
}

/// Certificates per purpose (`make-certs.sh`): only the router's is a server certificate
/// with the router's names. An impostor router holding any role's key and certificate (the
/// review's attack: a viewer's) is refused by an operator's client as the shipped profile
/// configures it (mutual TLS, the CA, the router's name checked); the router's own
/// certificate on the same fake is accepted, so the refusal is the certificate's.
#[test]
fn no_role_certificate_can_pose_as_the_router() {
    let dir = std::env::temp_dir().join(format!("router-fake-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let certs_dir = dir.join("certs");
    certs(&certs_dir);
    let operator = |port: u16| {
        write(
            &dir.join(format!("operator-{port}.json5")),
            &format!(
                r#"{{
  connect: {{ endpoints: ["tls/localhost:{port}"], timeout_ms: 3000 }},
  transport: {{ link: {{ tls: {{
    root_ca_certificate: "{ca}", connect_private_key: "{k}", connect_certificate: "{c}",
    enable_mtls: true, verify_name_on_connect: true,
  }} }} }},
}}"#,
                ca = certs_dir.join("ca.crt").display(),
                k = certs_dir.join("operator.key").display(),
                c = certs_dir.join("operator.crt").display(),
            ),
        )
    };
    for role in ["viewer", "operator", "executor", "robot", "planner"] {
        let port = free_port();
        let fake = fake_router(&certs_dir, role, port).expect("the fake router listens");
        assert!(
            client(&operator(port)).is_err(),
            "an operator's client took a fake router holding the {role}'s certificate"
        );
        fake.close().wait().unwrap();
    }
    let port = free_port();
    let genuine = fake_router(&certs_dir, "router", port).expect("listens");
    let c = client(&operator(port)).expect("the router's own certificate is accepted");
    c.close().wait().unwrap();
    genuine.close().wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
