//! The service's one error type, mapped once to a gRPC status and once to an HTTP response.

use axum::http::StatusCode;

/// Result with the service error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything the service can report to a client or operator.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The request is malformed or its values are out of range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// The named resource does not exist.
    #[error("not found: {0}")]
    NotFound(String),
    /// The resource is in a state that forbids the request (e.g. a closed session).
    #[error("failed precondition: {0}")]
    FailedPrecondition(String),
    /// The resource already exists.
    #[error("already exists: {0}")]
    AlreadyExists(String),
    /// The server is overloaded or shutting down.
    #[error("unavailable: {0}")]
    Unavailable(String),
    /// The caller is not authenticated.
    #[error("unauthenticated: {0}")]
    Unauthenticated(String),
    /// A database failure.
    #[error("database: {0}")]
    Database(#[from] sqlx::Error),
    /// A migration failure at start-up.
    #[error("migration: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// A file or socket failure.
    #[error("io: {0}")]
    Io(#[from] std::io::Error),
    /// A bug or an unexpected state.
    #[error("internal: {0}")]
    Internal(String),
}

impl Error {
    /// A stable machine-readable code, used in REST error bodies.
    pub fn code(&self) -> &'static str {
        match self {
            Error::InvalidArgument(_) => "invalid_argument",
            Error::NotFound(_) => "not_found",
            Error::FailedPrecondition(_) => "failed_precondition",
            Error::AlreadyExists(_) => "already_exists",
            Error::Unavailable(_) => "unavailable",
            Error::Unauthenticated(_) => "unauthenticated",
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_) => {
                "internal"
            }
        }
    }

    /// The HTTP status for this error.
    pub fn http_status(&self) -> StatusCode {
        match self {
            Error::InvalidArgument(_) => StatusCode::BAD_REQUEST,
            Error::NotFound(_) => StatusCode::NOT_FOUND,
            Error::FailedPrecondition(_) | Error::AlreadyExists(_) => StatusCode::CONFLICT,
            Error::Unavailable(_) => StatusCode::SERVICE_UNAVAILABLE,
            Error::Unauthenticated(_) => StatusCode::UNAUTHORIZED,
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_) => {
                StatusCode::INTERNAL_SERVER_ERROR
            }
        }
    }
}

impl From<Error> for tonic::Status {
    fn from(e: Error) -> Self {
        let msg = e.to_string();
        match e {
            Error::InvalidArgument(_) => tonic::Status::invalid_argument(msg),
            Error::NotFound(_) => tonic::Status::not_found(msg),
            Error::FailedPrecondition(_) => tonic::Status::failed_precondition(msg),
            Error::AlreadyExists(_) => tonic::Status::already_exists(msg),
            Error::Unavailable(_) => tonic::Status::unavailable(msg),
            Error::Unauthenticated(_) => tonic::Status::unauthenticated(msg),
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_) => {
                tonic::Status::internal(msg)
            }
        }
    }
}

impl axum::response::IntoResponse for Error {
    fn into_response(self) -> axum::response::Response {
        let body = serde_json::json!({"error": {"code": self.code(), "message": self.to_string()}});
        (self.http_status(), axum::Json(body)).into_response()
    }
}

impl From<gs_core::CoreError> for Error {
    fn from(e: gs_core::CoreError) -> Self {
        Error::InvalidArgument(e.to_string())
    }
}
