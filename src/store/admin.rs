//! PostgreSQL administration used by tests and set-up: a fresh database next to a given one.

/// Whether `name` is safe to splice into DDL: lowercase ASCII letters, digits and '_'.
fn valid_db_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 63
        && name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
        && !name.as_bytes()[0].is_ascii_digit()
}

/// `url` with its database path replaced by `name` (query parameters kept).
pub fn with_database(url: &str, name: &str) -> crate::Result<String> {
    let (base, query) = match url.split_once('?') {
        Some((b, q)) => (b, Some(q)),
        None => (url, None),
    };
    let authority_start = base.find("://").map(|i| i + 3).ok_or_else(|| {
        crate::Error::InvalidArgument(format!("database URL {url:?} has no scheme"))
    })?;
    let root = match base[authority_start..].find('/') {
        Some(i) => &base[..authority_start + i],
        None => base,
    };
    Ok(match query {
        Some(q) => format!("{root}/{name}?{q}"),
        None => format!("{root}/{name}"),
    })
}

/// Creates the empty PostgreSQL database `name` on the server of `url` and returns its URL.
pub async fn create_postgres_database(url: &str, name: &str) -> crate::Result<String> {
    if !valid_db_name(name) {
        return Err(crate::Error::InvalidArgument(format!(
            "database name {name:?}: use lowercase letters, digits and '_'"
        )));
    }
    use sqlx::Connection;
    let mut conn = sqlx::PgConnection::connect(url).await?;
    // The name was checked above, so splicing it into the DDL is safe.
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE \"{name}\"")))
        .execute(&mut conn)
        .await?;
    conn.close().await?;
    with_database(url, name)
}

/// Creates a fresh database `gs_test_<random>` for one test and returns its URL.
pub async fn create_test_database(url: &str) -> crate::Result<String> {
    let name = format!("gs_test_{}", uuid::Uuid::new_v4().simple());
    create_postgres_database(url, &name).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_database_and_keeps_the_query() {
        let u = with_database(
            "postgres://postgres@127.0.0.1:55432/postgres?sslmode=disable",
            "x_1",
        );
        assert_eq!(
            u.ok().as_deref(),
            Some("postgres://postgres@127.0.0.1:55432/x_1?sslmode=disable")
        );
        let u = with_database("postgres://u:p@host:5432", "db");
        assert_eq!(u.ok().as_deref(), Some("postgres://u:p@host:5432/db"));
    }

    #[test]
    fn refuses_names_that_need_quoting() {
        assert!(!valid_db_name("a\"; DROP"));
        assert!(!valid_db_name("1abc"));
        assert!(!valid_db_name(""));
        assert!(valid_db_name("gs_test_0af3"));
    }
}
