//! Service replies that wait until the client can hear them.
//!
//! A ROS 2 client (rclpy/rclcpp on rmw_fastrtps) creates its reply reader and its request
//! writer together and may send a request the moment *it* has matched the server. This
//! participant learns of the client's two endpoints from two separate SEDP announcements,
//! so the request can arrive before the reply reader is known. A reliable, volatile writer
//! never sends a sample to a reader it matches after the write, so such a reply is lost and
//! the client waits forever (seen in CI: `get_parameters` timing out on a fresh
//! `AsyncParameterClient`).
//!
//! rmw_fastrtps closes the race on the server side (`ServicePubListener::
//! check_for_subscription`): a Fast DDS client puts the GUID of its reply reader in the
//! request's related_sample_identity, which ros2-client hands us as `RmwRequestId::
//! writer_gid`, and the server waits for that reader before it writes. [`ReplyGate`] does
//! the same with RustDDS's discovery database. Clients that send their writer's GUID there
//! instead (other DDS vendors) are answered at once, as before.

use std::time::Duration;

use ros2_client::service::Server;
use ros2_client::{Message, RmwRequestId};
use rustdds::{DomainParticipant, GUID};

/// How long a reply waits for the client's reader before it is sent anyway. A lost SEDP
/// packet is repaired at the next heartbeat (Fast DDS: 3 s period on builtin endpoints).
pub const READER_WAIT: Duration = Duration::from_secs(4);
/// RustDDS's discovery thread puts the reader in its database, then tells the event loop,
/// which matches it to our writer before it runs queued writes. The pause covers a write
/// queued between those two steps.
const MATCH_SETTLE: Duration = Duration::from_millis(20);
const POLL: Duration = Duration::from_millis(2);

/// What waiting for the reader found, for the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReaderWait {
    /// The reader was already known (or the client names no reader): sent at once.
    Known,
    /// The reader was discovered after this long.
    Discovered(Duration),
    /// Not discovered within the gate's limit; sent anyway.
    TimedOut,
}

/// Sends service replies once the requesting client's reply reader is discovered.
#[derive(Clone)]
pub struct ReplyGate {
    participant: DomainParticipant,
    limit: Duration,
}

impl ReplyGate {
    /// A gate on `participant`'s discovery that waits at most [`READER_WAIT`].
    pub fn new(participant: DomainParticipant) -> Self {
        Self::with_limit(participant, READER_WAIT)
    }

    pub fn with_limit(participant: DomainParticipant, limit: Duration) -> Self {
        ReplyGate { participant, limit }
    }

    /// The longest a reply waits for its client.
    pub fn wait_limit(&self) -> Duration {
        self.limit
    }

    fn knows_reader(&self, reader: GUID) -> bool {
        self.participant
            .discovered_readers()
            .iter()
            .any(|r| r.reader_proxy.remote_reader_guid == reader)
    }

    /// Waits (at most [`Self::wait_limit`]) until the reader that `id` names is discovered.
    pub async fn wait_for_client(&self, id: &RmwRequestId) -> ReaderWait {
        self.wait_for_reader(GUID::from(id.writer_gid)).await
    }

    async fn wait_for_reader(&self, guid: GUID) -> ReaderWait {
        if !guid.entity_id.entity_kind.is_reader() || self.knows_reader(guid) {
            return ReaderWait::Known;
        }
        let start = tokio::time::Instant::now();
        while start.elapsed() < self.limit {
            tokio::time::sleep(POLL).await;
            if self.knows_reader(guid) {
                tokio::time::sleep(MATCH_SETTLE).await;
                return ReaderWait::Discovered(start.elapsed());
            }
        }
        ReaderWait::TimedOut
    }

    /// [`Self::wait_for_client`], then the reply. The wait's outcome is returned with the
    /// send's, so the caller can log a reply that may not have been heard.
    pub async fn send<Req, Resp>(
        &self,
        server: &Server<Req, Resp>,
        id: RmwRequestId,
        response: Resp,
    ) -> (ReaderWait, Result<(), String>)
    where
        Req: Message + 'static,
        Resp: Message + 'static,
    {
        let wait = self.wait_for_client(&id).await;
        let sent = server
            .async_send_response(id, response)
            .await
            .map_err(|e| format!("{e:?}"));
        (wait, sent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustdds::{no_key, QosPolicyBuilder, RTPSEntity, TopicKind};
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize)]
    struct Ping(u32);

    /// A participant on its own domain, so parallel tests and other graphs stay apart.
    fn participant(domain: u16) -> DomainParticipant {
        DomainParticipant::new(domain).expect("a DDS participant")
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn waits_for_a_reader_that_is_discovered_later() {
        let domain = 150 + (std::process::id() % 50) as u16;
        let server = participant(domain);
        let gate = ReplyGate::with_limit(server.clone(), Duration::from_secs(20));
        let client = participant(domain);
        let qos = QosPolicyBuilder::new().build();
        let topic = client
            .create_topic(
                "rr/gate_testReply".to_string(),
                "Ping".to_string(),
                &qos,
                TopicKind::NoKey,
            )
            .unwrap();
        let subscriber = client.create_subscriber(&qos).unwrap();
        let reader: no_key::DataReader<Ping> = subscriber
            .create_datareader_no_key_cdr(&topic, None)
            .unwrap();
        let guid = reader.guid();
        assert!(guid.entity_id.entity_kind.is_reader());

        // Asked at once, the reader is not yet known (SPDP and SEDP take round trips):
        // the gate must wait for its discovery.
        let waited = gate.wait_for_reader(guid).await;
        assert!(matches!(waited, ReaderWait::Discovered(_)), "{waited:?}");
        assert!(gate.knows_reader(guid));
        // Now known: no wait.
        assert_eq!(gate.wait_for_reader(guid).await, ReaderWait::Known);
    }

    #[tokio::test]
    async fn gives_up_on_a_reader_that_never_appears_and_skips_writer_ids() {
        let domain = 200 + (std::process::id() % 30) as u16;
        let server = participant(domain);
        let limit = Duration::from_millis(150);
        let gate = ReplyGate::with_limit(server.clone(), limit);
        // A reader GUID nobody has (entity kind 0x04, user reader without key).
        let mut bytes = [7u8; 16];
        bytes[15] = 0x04;
        let ghost = GUID::from_bytes(bytes);
        assert!(ghost.entity_id.entity_kind.is_reader());
        let t0 = tokio::time::Instant::now();
        assert_eq!(gate.wait_for_reader(ghost).await, ReaderWait::TimedOut);
        assert!(t0.elapsed() >= limit);
        // A client that names its request writer (not Fast DDS) is answered at once.
        bytes[15] = 0x03;
        let writer = GUID::from_bytes(bytes);
        assert_eq!(gate.wait_for_reader(writer).await, ReaderWait::Known);
    }
}
