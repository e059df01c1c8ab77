//! The topic table's QoS (plain data in `pursuit_msgs::topics`) as ros2-client profiles, so
//! every reader and writer of a topic offers exactly what the table says and rclpy peers built
//! from the same table match.

use pursuit_msgs::topics::{Durability, Qos, Reliability};
use ros2_client::qos::{self, History, QosProfile, WhenFull};
use std::time::Duration;

/// How long a reliable `publish` may wait for room in the send window before it reports
/// `WouldBlock`. Short: the protocol re-sends, and a node must not stall its loop on one peer.
pub const RELIABLE_MAX_BLOCKING: Duration = Duration::from_millis(100);

pub fn profile(q: &Qos) -> QosProfile {
    let reliability = match q.reliability {
        Reliability::Reliable => qos::Reliability::Reliable {
            when_full: WhenFull::Wait(RELIABLE_MAX_BLOCKING),
        },
        Reliability::BestEffort => qos::Reliability::BestEffort,
    };
    let durability = match q.durability {
        Durability::Volatile => qos::Durability::Volatile,
        Durability::TransientLocal => qos::Durability::TransientLocal,
    };
    QosProfile::publisher_default()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast {
            depth: q.depth.max(1) as usize,
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pursuit_msgs::topics;

    #[test]
    fn every_topic_maps_field_by_field() {
        for t in topics::ALL {
            let p = profile(&t.qos);
            let reliable = matches!(p.reliability, qos::Reliability::Reliable { .. });
            assert_eq!(
                reliable,
                t.qos.reliability == Reliability::Reliable,
                "{}",
                t.name
            );
            let latched = p.durability == qos::Durability::TransientLocal;
            assert_eq!(
                latched,
                t.qos.durability == Durability::TransientLocal,
                "{}",
                t.name
            );
            assert_eq!(
                p.history,
                History::KeepLast {
                    depth: t.qos.depth as usize
                },
                "{}",
                t.name
            );
            assert_eq!(p.deadline, None);
            assert_eq!(p.lifespan, None);
        }
    }

    #[test]
    fn result_is_latched_and_moves_are_deep() {
        let r = profile(&topics::RESULT.qos);
        assert_eq!(r.durability, qos::Durability::TransientLocal);
        let m = profile(&topics::MOVES.qos);
        assert!(matches!(m.history, History::KeepLast { depth } if depth >= 128));
    }

    #[test]
    fn best_effort_and_bad_depth() {
        let p = profile(&Qos {
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
            depth: 0,
        });
        assert_eq!(p.reliability, qos::Reliability::BestEffort);
        assert_eq!(p.history, History::KeepLast { depth: 1 });
    }

    #[test]
    fn survives_the_rustdds_conversion() {
        for t in topics::ALL {
            let p = profile(&t.qos);
            let dds: ros2_client::ros2::QosPolicies = (&p).into();
            let back: QosProfile = (&dds).into();
            assert_eq!(p, back, "{}", t.name);
        }
    }
}
