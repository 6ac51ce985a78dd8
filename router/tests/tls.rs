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

/// A fresh directory for test `tag` with the project's certificates in its `certs/`.
fn fresh(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("router-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let certs_dir = dir.join("certs");
    certs(&certs_dir);
    (dir, certs_dir)
}

/// `who`'s session to the router on `port`, as the shipped profile connects.
fn connect_as(dir: &Path, certs: &Path, who: &str, port: u16) -> zenoh::Session {
    client(&mtls_client_file(dir, certs, who, port, 20_000))
        .unwrap_or_else(|e| panic!("{who} connects: {e}"))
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

/// A client file as the shipped profile's: mutual TLS with `who`'s key and certificate from
/// `certs`, the CA there, the router's name checked, connecting to `port` on localhost for
/// at most `timeout_ms` (a router binary just started may need seconds under load).
fn mtls_client_file(dir: &Path, certs: &Path, who: &str, port: u16, timeout_ms: u32) -> String {
    write(
        &dir.join(format!("{who}-{port}.json5")),
        &format!(
            r#"{{
  connect: {{ endpoints: ["tls/localhost:{port}"], timeout_ms: {timeout_ms} }},
  transport: {{ link: {{ tls: {{
    root_ca_certificate: "{ca}", connect_private_key: "{k}", connect_certificate: "{c}",
    enable_mtls: true, verify_name_on_connect: true,
  }} }} }},
}}"#,
            ca = certs.join("ca.crt").display(),
            k = certs.join(format!("{who}.key")).display(),
            c = certs.join(format!("{who}.crt")).display(),
        ),
    )
}

/// The JSON5 lines of a mutual-TLS listener on `port` with `name`'s key and certificate
/// from `certs`, taking clients of the CA `ca`.
fn tls_listener(port: u16, ca: &Path, certs: &Path, name: &str) -> String {
    format!(
        r#"  listen: {{ endpoints: ["tls/localhost:{port}"] }},
  transport: {{ link: {{ tls: {{
    root_ca_certificate: "{ca}", listen_private_key: "{k}", listen_certificate: "{c}",
    enable_mtls: true,
  }} }} }},"#,
        ca = ca.display(),
        k = certs.join(format!("{name}.key")).display(),
        c = certs.join(format!("{name}.crt")).display(),
    )
}

/// A fake router on the client's endpoint, a zenoh router in this process listening with
/// `name`'s key and certificate from `certs`, taking clients of the CA `clients_ca` (an
/// impostor takes anyone: the refusal under test is the client's).
fn fake_router(
    certs: &Path,
    name: &str,
    port: u16,
    clients_ca: &Path,
) -> Result<zenoh::Session, String> {
    let file = write(
        &certs.join(format!("fake-{name}.json5")),
        &format!(
            r#"{{
{listener}
}}"#,
            listener = tls_listener(port, clients_ca, certs, name),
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
/// certificate on the same fake is accepted, so the refusal is the certificate's; another
/// CA's router certificate for the same name is refused too.
#[test]
fn no_role_certificate_can_pose_as_the_router() {
    let (dir, certs_dir) = fresh("fake");
    let operator = |port: u16| mtls_client_file(&dir, &certs_dir, "operator", port, 3000);
    let ours = certs_dir.join("ca.crt");
    for role in ["viewer", "operator", "executor", "robot", "planner"] {
        let port = free_port();
        let fake = fake_router(&certs_dir, role, port, &ours).expect("the fake router listens");
        assert!(
            client(&operator(port)).is_err(),
            "an operator's client took a fake router holding the {role}'s certificate"
        );
        fake.close().wait().unwrap();
    }
    // A router certificate for the right name from another CA (the review's second
    // attack, short of a publicly trusted one: docs/SECURITY.md says what is trusted).
    let other = dir.join("other-ca");
    certs(&other);
    let port = free_port();
    let impostor = fake_router(&other, "router", port, &ours).expect("listens");
    assert!(
        client(&operator(port)).is_err(),
        "an operator's client took another CA's router certificate for its router's name"
    );
    impostor.close().wait().unwrap();
    let port = free_port();
    let genuine = fake_router(&certs_dir, "router", port, &ours).expect("listens");
    let c = client(&operator(port)).expect("the router's own certificate is accepted");
    c.close().wait().unwrap();
    genuine.close().wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

fn issue(certs: &Path, role: &str, name: &str) {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/issue-cert.sh");
    let ok = Command::new("bash")
        .arg(script)
        .args([certs.as_os_str(), role.as_ref(), name.as_ref()])
        .stdout(Stdio::null())
        .status()
        .expect("issue-cert runs");
    assert!(ok.success(), "issue-cert failed");
}

/// A router whose access-control list lets the common names `publishers` put on
/// `acl-test/**` and the viewer subscribe there; its stderr goes to `err`.
fn acl_router(dir: &Path, certs: &Path, port: u16, publishers: &[&str], err: &Path) -> Router {
    let names = publishers
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    let file = write(
        &dir.join(format!("acl-{port}-{}.json5", publishers.len())),
        &format!(
            r#"{{
{listener}
  access_control: {{
    enabled: true, default_permission: "deny",
    rules: [
      {{ id: "deliver", flows: ["egress"], messages: ["put", "declare_subscriber"],
         key_exprs: ["acl-test/**"], permission: "allow" }},
      {{ id: "publish", flows: ["ingress"], messages: ["put"], key_exprs: ["acl-test/**"],
         permission: "allow" }},
      {{ id: "watch", flows: ["ingress"], messages: ["declare_subscriber"],
         key_exprs: ["acl-test/**"], permission: "allow" }},
    ],
    subjects: [
      {{ id: "operators", cert_common_names: [{names}] }},
      {{ id: "viewers", cert_common_names: ["viewer"] }},
    ],
    policies: [
      {{ subjects: ["operators"], rules: ["deliver", "publish"] }},
      {{ subjects: ["viewers"], rules: ["deliver", "watch"] }},
    ],
  }},
}}"#,
            listener = tls_listener(port, &certs.join("ca.crt"), certs, "router"),
        ),
    );
    Router(
        Command::new(env!("CARGO_BIN_EXE_router"))
            .args(["--zenoh-config", &file, "--id", "acl-test"])
            .stderr(std::fs::File::create(err).unwrap())
            .spawn()
            .expect("the router starts"),
    )
}

/// One identity each (`issue-cert.sh`: CN `operator:alice`, `operator:bob`), admitted by
/// name in the router's list; revoking alice is removing her name and restarting the router
/// (docs/SECURITY.md): her session comes back (her certificate is still the CA's), the
/// router says that session matches no subject, her puts are dropped, bob's still pass.
#[test]
fn an_identity_is_revoked_by_removing_its_name_from_the_acl() {
    let (dir, certs_dir) = fresh("revoke");
    issue(&certs_dir, "operator", "alice");
    issue(&certs_dir, "operator", "bob");
    let port = free_port();
    let client_of = |who: &str| connect_as(&dir, &certs_dir, who, port);
    let err1 = dir.join("router1.err");
    let first = acl_router(
        &dir,
        &certs_dir,
        port,
        &["operator:alice", "operator:bob"],
        &err1,
    );
    let (alice, bob, viewer) = (
        client_of("operator-alice"),
        client_of("operator-bob"),
        client_of("viewer"),
    );
    let sub = viewer.declare_subscriber("acl-test/**").wait().unwrap();
    // Until `who`'s put is seen by the viewer (a bounded wait), or `T` passes: whether it was.
    let gets_through = |who: &zenoh::Session, key: &str| {
        let t0 = Instant::now();
        while t0.elapsed() < T {
            who.put(key, "hi").wait().unwrap();
            while let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(50)) {
                if s.key_expr().as_str() == key {
                    return true;
                }
            }
        }
        false
    };
    assert!(
        gets_through(&alice, "acl-test/alice"),
        "alice, named, publishes"
    );
    assert!(gets_through(&bob, "acl-test/bob"), "bob, named, publishes");
    drop(first);
    let err2 = dir.join("router2.err");
    let _second = acl_router(&dir, &certs_dir, port, &["operator:bob"], &err2);
    // Bob's put through the restarted router: the sessions are back.
    assert!(
        gets_through(&bob, "acl-test/bob"),
        "bob publishes after the restart"
    );
    let t0 = Instant::now();
    while !std::fs::read_to_string(&err2)
        .unwrap_or_default()
        .contains("router: access:")
    {
        assert!(
            t0.elapsed() < T,
            "the router never said alice matches no subject"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // The router names the session (its zid), and it is alice's.
    let said = std::fs::read_to_string(&err2).unwrap();
    assert!(said.contains(&alice.zid().to_string()), "{said}");
    assert!(!said.contains(&bob.zid().to_string()), "{said}");
    // For a while, alice's puts never reach the viewer while bob's keep coming.
    let (mut bobs, t0) = (0, Instant::now());
    while t0.elapsed() < Duration::from_secs(2) {
        alice.put("acl-test/alice", "hi").wait().unwrap();
        bob.put("acl-test/bob", "hi").wait().unwrap();
        while let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(20)) {
            assert_ne!(s.key_expr().as_str(), "acl-test/alice", "alice was revoked");
            bobs += 1;
        }
    }
    assert!(bobs > 0, "bob's puts kept coming");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `openssl` arguments for a new P-256 key (`key`) and its request (`csr`) for common name
/// `cn`.
fn key_request(cn: &str, key: &str, csr: &str) -> Vec<String> {
    [
        "req",
        "-newkey",
        "ec",
        "-pkeyopt",
        "ec_paramgen_curve:prime256v1",
        "-nodes",
        "-subj",
        &format!("/CN={cn}"),
        "-keyout",
        key,
        "-out",
        csr,
    ]
    .map(String::from)
    .to_vec()
}

/// A client certificate of the CA in `certs` with common name `cn`, as `file`.{key,crt}.
fn client_cert(certs: &Path, cn: &str, file: &str) {
    let run = |args: &[&str]| {
        let ok = Command::new("openssl")
            .args(args)
            .current_dir(certs)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .expect("openssl runs");
        assert!(ok.success(), "openssl {args:?}");
    };
    let (key, csr, crt, ext) = (
        format!("{file}.key"),
        format!("{file}.csr"),
        format!("{file}.crt"),
        format!("{file}.ext"),
    );
    std::fs::write(certs.join(&ext), "extendedKeyUsage=clientAuth\n").unwrap();
    let req = key_request(cn, &key, &csr);
    run(&req.iter().map(String::as_str).collect::<Vec<_>>());
    run(&[
        "x509",
        "-req",
        "-in",
        &csr,
        "-CA",
        "ca.crt",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-days",
        "1",
        "-extfile",
        &ext,
        "-out",
        &crt,
    ]);
}

/// Common names that nearly match a role's (`Robot`, `robot ` with a trailing space) are
/// not that role: the router's list matches names exactly, so their sessions match no
/// subject and what they send is dropped, while the role's own name passes.
#[test]
fn near_miss_common_names_are_not_the_role() {
    let (dir, certs_dir) = fresh("near");
    client_cert(&certs_dir, "Robot", "capital");
    client_cert(&certs_dir, "robot ", "spaced");
    let port = free_port();
    let err = dir.join("router.err");
    let _router = acl_router(&dir, &certs_dir, port, &["robot"], &err);
    let client_of = |who: &str| connect_as(&dir, &certs_dir, who, port);
    let viewer = client_of("viewer");
    let sub = viewer.declare_subscriber("acl-test/**").wait().unwrap();
    let (robot, capital, spaced) = (
        client_of("robot"),
        client_of("capital"),
        client_of("spaced"),
    );
    // The real name's put gets through (the router and every session are up)...
    let t0 = Instant::now();
    'through: loop {
        assert!(t0.elapsed() < T, "the robot's put never got through");
        robot.put("acl-test/robot", "hi").wait().unwrap();
        while let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(50)) {
            if s.key_expr().as_str() == "acl-test/robot" {
                break 'through;
            }
        }
    }
    // ...the near misses are named as matching no subject, and their puts never arrive.
    let t0 = Instant::now();
    loop {
        let said = std::fs::read_to_string(&err).unwrap_or_default();
        if [&capital, &spaced]
            .iter()
            .all(|c| said.contains(&format!("{} did not match", c.zid())))
        {
            assert!(!said.contains(&format!("{} did not match", robot.zid())));
            break;
        }
        assert!(
            t0.elapsed() < T,
            "the router did not name both near misses: {said}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(1) {
        capital.put("acl-test/capital", "hi").wait().unwrap();
        spaced.put("acl-test/spaced", "hi").wait().unwrap();
        robot.put("acl-test/robot", "hi").wait().unwrap();
        while let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(20)) {
            assert_eq!(
                s.key_expr().as_str(),
                "acl-test/robot",
                "a near miss got through"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A certificate of the CA in `certs` that expired in 2020 (valid 2020-01-01 to
/// 2020-01-02), common name `cn`, with the extensions `ext` (`openssl ca`: OpenSSL 3.0's
/// `x509` sets no dates in the past), as `file`.{key,crt}.
fn expired_cert(certs: &Path, cn: &str, file: &str, ext: &str) {
    let run = |args: &[&str]| {
        let out = Command::new("openssl")
            .args(args)
            .current_dir(certs)
            .output()
            .expect("openssl runs");
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let db = certs.join(format!("{file}-db"));
    std::fs::create_dir_all(&db).unwrap();
    std::fs::write(db.join("index.txt"), "").unwrap();
    std::fs::write(db.join("serial"), "1000\n").unwrap();
    let cnf = format!(
        "[ca]\ndefault_ca = here\n[here]\ndatabase = {d}/index.txt\nnew_certs_dir = {d}\n\
         serial = {d}/serial\ndefault_md = sha256\npolicy = any\nunique_subject = no\n\
         [any]\ncommonName = supplied\n[ext]\n{ext}\n",
        d = db.display()
    );
    let cnf_file = format!("{file}.cnf");
    std::fs::write(certs.join(&cnf_file), cnf).unwrap();
    let (key, csr, crt) = (
        format!("{file}.key"),
        format!("{file}.csr"),
        format!("{file}.crt"),
    );
    let req = key_request(cn, &key, &csr);
    run(&req.iter().map(String::as_str).collect::<Vec<_>>());
    run(&[
        "ca",
        "-batch",
        "-config",
        &cnf_file,
        "-cert",
        "ca.crt",
        "-keyfile",
        "ca.key",
        "-in",
        &csr,
        "-out",
        &crt,
        "-notext",
        "-extensions",
        "ext",
        "-startdate",
        "20200101000000Z",
        "-enddate",
        "20200102000000Z",
    ]);
}

/// An expired certificate of the project's CA is refused both ways: a robot's client
/// certificate by the router (mutual TLS) while the robot's current one is admitted, and a
/// router certificate for the router's own names by an operator's client.
#[test]
fn an_expired_certificate_is_refused_both_ways() {
    let (dir, certs_dir) = fresh("expired");
    expired_cert(
        &certs_dir,
        "robot",
        "robot-expired",
        "extendedKeyUsage=clientAuth",
    );
    expired_cert(
        &certs_dir,
        "router",
        "router-expired",
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth",
    );
    // Only their dates are wrong: each chains to the CA when time is not checked.
    for file in ["robot-expired.crt", "router-expired.crt"] {
        let verify = |extra: &[&str]| {
            Command::new("openssl")
                .args(["verify", "-CAfile", "ca.crt"])
                .args(extra)
                .arg(file)
                .current_dir(&certs_dir)
                .output()
                .expect("openssl runs")
        };
        assert!(
            verify(&["-no_check_time"]).status.success(),
            "{file} chains"
        );
        let dated = verify(&[]);
        let said = format!(
            "{}{}",
            String::from_utf8_lossy(&dated.stdout),
            String::from_utf8_lossy(&dated.stderr)
        );
        assert!(
            !dated.status.success() && said.contains("expired"),
            "{file} is expired: {said}"
        );
    }
    let ours = certs_dir.join("ca.crt");
    let port = free_port();
    let router = fake_router(&certs_dir, "router", port, &ours).expect("the router listens");
    let robot = |who: &str| client(&mtls_client_file(&dir, &certs_dir, who, port, 3000));
    assert!(
        robot("robot-expired").is_err(),
        "the router took an expired robot certificate"
    );
    robot("robot")
        .expect("the robot's current certificate is admitted")
        .close()
        .wait()
        .unwrap();
    router.close().wait().unwrap();
    let port = free_port();
    let stale = fake_router(&certs_dir, "router-expired", port, &ours).expect("listens");
    assert!(
        client(&mtls_client_file(&dir, &certs_dir, "operator", port, 3000)).is_err(),
        "an operator's client took the router's expired certificate"
    );
    stale.close().wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
