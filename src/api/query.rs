//! A query-string extractor whose rejection is the service's JSON error (axum's is plain text).

use axum::extract::{FromRequestParts, Query};
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

/// Like `axum::extract::Query`, but a malformed query string is a 400 with the JSON error
/// body, naming the parameter and why (e.g. "limit: invalid digit found in string").
#[derive(Debug, Clone, Copy, Default)]
pub struct ApiQuery<T>(pub T);

impl<T, S> FromRequestParts<S> for ApiQuery<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = crate::Error;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match Query::<T>::from_request_parts(parts, state).await {
            Ok(Query(v)) => Ok(ApiQuery(v)),
            Err(rejection) => Err(crate::Error::InvalidArgument(format!(
                "query string: {}",
                rejection
                    .body_text()
                    .trim_start_matches("Failed to deserialize query string: ")
            ))),
        }
    }
}

/// Largest page size any list endpoint takes (the spec's `maximum` of every `limit`).
pub const MAX_PAGE: u32 = 100_000;
/// Largest `offset` (the spec's int32 range).
pub const MAX_OFFSET: u32 = i32::MAX as u32;

/// Where a page lies in its whole list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, utoipa::ToSchema)]
pub struct Paging {
    /// Items in the whole list.
    pub total: u64,
    /// The page size used.
    pub limit: u32,
    /// Items skipped before this page.
    pub offset: u32,
}

/// Cuts the page `offset .. offset + limit` (limit defaulting to `default`) out of `items`;
/// INVALID_ARGUMENT when a bound is out of range.
pub fn page_of<T>(
    items: Vec<T>,
    limit: Option<u32>,
    offset: Option<u32>,
    default: u32,
) -> crate::Result<(Vec<T>, Paging)> {
    let limit = limit.unwrap_or(default);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(crate::Error::InvalidArgument(format!(
            "limit: {limit} is outside 1..={MAX_PAGE}"
        )));
    }
    let offset = offset.unwrap_or(0);
    if offset > MAX_OFFSET {
        return Err(crate::Error::InvalidArgument(format!(
            "offset: {offset} is over the maximum {MAX_OFFSET}"
        )));
    }
    let total = items.len() as u64;
    let page = items
        .into_iter()
        .skip(offset as usize)
        .take(limit as usize)
        .collect();
    Ok((
        page,
        Paging {
            total,
            limit,
            offset,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pages_cut_and_report_their_place() {
        let (p, g) = page_of((0..10).collect(), Some(3), Some(8), 5).expect("page");
        assert_eq!(p, vec![8, 9]);
        assert_eq!((g.total, g.limit, g.offset), (10, 3, 8));
        let (p, _) = page_of((0..10).collect::<Vec<_>>(), None, None, 4).expect("page");
        assert_eq!(p.len(), 4);
        assert!(page_of(vec![1], Some(0), None, 4).is_err());
        assert!(page_of(vec![1], Some(MAX_PAGE + 1), None, 4).is_err());
        assert!(page_of(vec![1], None, Some(MAX_OFFSET + 1), 4).is_err());
    }
}
