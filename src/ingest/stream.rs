//! One StreamFrames call: a reader task submits frames to the session pipeline, a forwarder
//! task sends their acks back in arrival order.

use crate::pipeline::{ack, Pipeline};
use crate::proto::{self, AckStatus, FrameAck};
use crate::service::Sessions;
use std::sync::Arc;
use tokio::sync::{mpsc, oneshot};
use tokio_stream::wrappers::ReceiverStream;
use tonic::Status;

/// The response stream type.
pub type AckStream = ReceiverStream<Result<FrameAck, Status>>;

/// Acks waiting to be sent, per stream; when the drone reads slowly, reading more frames
/// waits (this stream only).
const PENDING_ACKS: usize = 256;
/// Acks buffered in the response stream.
const ACK_BUFFER: usize = 64;

/// The next thing to send, in arrival order.
enum Next {
    Ack(oneshot::Receiver<FrameAck>),
    Fail(Status),
}

/// Reads the first frame to learn the session (NOT_FOUND / FAILED_PRECONDITION as the call's
/// status), then runs the stream.
pub async fn start(
    sessions: Sessions,
    who: crate::service::auth::Principal,
    mut inbound: tonic::Streaming<proto::Frame>,
) -> Result<AckStream, Status> {
    let (out_tx, out_rx) = mpsc::channel(ACK_BUFFER);
    let Some(first) = inbound.message().await? else {
        return Ok(ReceiverStream::new(out_rx));
    };
    if first.session_id.is_empty() {
        return Err(Status::invalid_argument("frame has no session_id"));
    }
    // Only its own drone (or an admin) streams into a session; a stream is bound to the
    // session of its first frame, so this one check covers the whole call.
    sessions.may_stream(&who, &first.session_id).await?;
    // Attaching here turns an unknown or closed session into the call's status.
    sessions.attach(&first.session_id).await?;
    let (order_tx, order_rx) = mpsc::channel(PENDING_ACKS);
    tokio::spawn(forward(order_rx, out_tx));
    tokio::spawn(read(sessions, first, inbound, order_tx));
    Ok(ReceiverStream::new(out_rx))
}

async fn read(
    sessions: Sessions,
    first: proto::Frame,
    mut inbound: tonic::Streaming<proto::Frame>,
    order: mpsc::Sender<Next>,
) {
    let id = first.session_id.clone();
    let mut next = Some(first);
    while let Some(f) = next.take() {
        if !f.session_id.is_empty() && f.session_id != id {
            let (tx, rx) = oneshot::channel();
            let _ = tx.send(ack(
                f.seq,
                AckStatus::AckRejected,
                format!(
                    "frame names session {} on a stream of session {id}",
                    f.session_id
                ),
            ));
            if order.send(Next::Ack(rx)).await.is_err() {
                return;
            }
        } else {
            // The pipeline may have been closed (CloseSession) while the stream was open.
            let pipeline: Arc<Pipeline> = match sessions.attach(&id).await {
                Ok(p) => p,
                Err(e) => {
                    let _ = order.send(Next::Fail(e.into())).await;
                    return;
                }
            };
            let rx = pipeline.submit(f).await;
            if order.send(Next::Ack(rx)).await.is_err() {
                return;
            }
        }
        next = match inbound.message().await {
            Ok(m) => m,
            Err(status) => {
                // The drone went away; frames already submitted still complete.
                tracing::info!(session = %id, "stream ended: {}", status.message());
                None
            }
        };
    }
}

async fn forward(mut order: mpsc::Receiver<Next>, out: mpsc::Sender<Result<FrameAck, Status>>) {
    while let Some(n) = order.recv().await {
        let item = match n {
            Next::Ack(rx) => match rx.await {
                Ok(a) => Ok(a),
                Err(_) => Err(Status::internal("a frame was lost without an ack")),
            },
            Next::Fail(s) => Err(s),
        };
        let stop = item.is_err();
        if out.send(item).await.is_err() || stop {
            return;
        }
    }
}
