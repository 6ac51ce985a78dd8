//! What the router's integration tests share: the running router, killed when dropped.

use std::process::Child;

pub struct Router(pub Child);
impl Drop for Router {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}
