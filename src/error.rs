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
    /// A limit of the service is reached (open sessions); retry later or close something.
    #[error("resource exhausted: {0}")]
    ResourceExhausted(String),
    /// The caller is authenticated but its role or drone may not do this.
    #[error("permission denied: {0}")]
    PermissionDenied(String),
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
            Error::PermissionDenied(_) => "permission_denied",
            Error::ResourceExhausted(_) => "resource_exhausted",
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
            Error::PermissionDenied(_) => StatusCode::FORBIDDEN,
            Error::ResourceExhausted(_) => StatusCode::TOO_MANY_REQUESTS,
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_) => {
                StatusCode::INTERNAL_SERVER_ERROR
            }
        }
    }
}

/// A short random id that ties what a client was told to the server log's details.
pub fn new_error_id() -> String {
    let mut id = uuid::Uuid::new_v4().simple().to_string();
    id.truncate(12);
    id
}

impl Error {
    /// Whether the text is the server's own business (database, files, bugs): logged with an
    /// error id, never sent to clients.
    pub fn is_internal(&self) -> bool {
        matches!(
            self,
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_)
        )
    }

    /// What a client is told: the error itself, or for an internal one a plain message and
    /// the id under which the details were logged.
    pub fn client_message(&self) -> (String, Option<String>) {
        if !self.is_internal() {
            return (self.to_string(), None);
        }
        let id = new_error_id();
        tracing::error!(error_id = %id, "{self}");
        (
            format!("internal error; the server log has the details under error id {id}"),
            Some(id),
        )
    }
}

impl From<Error> for tonic::Status {
    fn from(e: Error) -> Self {
        let (msg, _) = e.client_message();
        match e {
            Error::InvalidArgument(_) => tonic::Status::invalid_argument(msg),
            Error::NotFound(_) => tonic::Status::not_found(msg),
            Error::FailedPrecondition(_) => tonic::Status::failed_precondition(msg),
            Error::AlreadyExists(_) => tonic::Status::already_exists(msg),
            Error::Unavailable(_) => tonic::Status::unavailable(msg),
            Error::Unauthenticated(_) => tonic::Status::unauthenticated(msg),
            Error::PermissionDenied(_) => tonic::Status::permission_denied(msg),
            Error::ResourceExhausted(_) => tonic::Status::resource_exhausted(msg),
            Error::Database(_) | Error::Migrate(_) | Error::Io(_) | Error::Internal(_) => {
                tonic::Status::internal(msg)
            }
        }
    }
}

impl axum::response::IntoResponse for Error {
    fn into_response(self) -> axum::response::Response {
        let (message, error_id) = self.client_message();
        let mut detail = serde_json::json!({"code": self.code(), "message": message});
        if let Some(id) = error_id {
            detail["error_id"] = serde_json::Value::String(id);
        }
        let body = serde_json::json!({ "error": detail });
        (self.http_status(), axum::Json(body)).into_response()
    }
}

impl From<gs_core::CoreError> for Error {
    fn from(e: gs_core::CoreError) -> Self {
        Error::InvalidArgument(e.to_string())
    }
}
