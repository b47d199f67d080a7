//! Typed errors, and the one place where they become C status codes.

use std::time::Duration;

/// Status codes of the C ABI (`vtex_status` in `vtex.h`; keep both in step).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok = 0,
    /// A pointer the header forbids to be NULL was NULL.
    NullPointer = 1,
    /// An argument is malformed (not UTF-8, bad options, a texture of another connection).
    InvalidArgument = 2,
    /// The filter name is not one this library knows.
    UnknownFilter = 3,
    /// The daemon could not be reached.
    Connect = 4,
    /// The daemon did not answer within the deadline.
    Deadline = 5,
    /// The daemon answered with an error (e.g. no such texture).
    Server = 6,
    /// The connection was made in another process: this one is a fork.
    Forked = 7,
    /// The daemon's answer breaks the contract.
    Protocol = 8,
    /// A bug in this library (a caught panic).
    Internal = 9,
}

impl Status {
    pub fn name(self) -> &'static str {
        self.c_name().to_str().unwrap_or("VTEX_ERR_INTERNAL")
    }

    /// The name as a C string (for `vtex_status_name`).
    pub fn c_name(self) -> &'static std::ffi::CStr {
        match self {
            Status::Ok => c"VTEX_OK",
            Status::NullPointer => c"VTEX_ERR_NULL",
            Status::InvalidArgument => c"VTEX_ERR_INVALID",
            Status::UnknownFilter => c"VTEX_ERR_UNKNOWN_FILTER",
            Status::Connect => c"VTEX_ERR_CONNECT",
            Status::Deadline => c"VTEX_ERR_DEADLINE",
            Status::Server => c"VTEX_ERR_SERVER",
            Status::Forked => c"VTEX_ERR_FORKED",
            Status::Protocol => c"VTEX_ERR_PROTOCOL",
            Status::Internal => c"VTEX_ERR_INTERNAL",
        }
    }

    pub fn from_code(code: i32) -> Option<Status> {
        const ALL: [Status; 10] = [
            Status::Ok,
            Status::NullPointer,
            Status::InvalidArgument,
            Status::UnknownFilter,
            Status::Connect,
            Status::Deadline,
            Status::Server,
            Status::Forked,
            Status::Protocol,
            Status::Internal,
        ];
        ALL.into_iter().find(|s| *s as i32 == code)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("argument `{0}` is NULL")]
    NullPointer(&'static str),
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    #[error(
        "unknown filter {0:?} (known: point, bilinear, trilinear, box, gaussian, reference; closest, linear, mipmap, disk, ewa, radial-bspline)"
    )]
    UnknownFilter(String),
    #[error("cannot reach the vtex daemon at {endpoint}: {reason}")]
    Connect { endpoint: String, reason: String },
    #[error("{what}: no answer from the vtex daemon at {endpoint} within {deadline:?}")]
    Deadline {
        what: &'static str,
        endpoint: String,
        deadline: Duration,
    },
    #[error("{what}: the vtex daemon at {endpoint} answered {code:?}: {message}")]
    Server {
        what: &'static str,
        endpoint: String,
        code: tonic::Code,
        message: String,
    },
    #[error(
        "this connection was made by process {owner}; process {current} is a fork of it \
         and must open its own connection"
    )]
    Forked { owner: u32, current: u32 },
    #[error("the vtex daemon broke the contract: {0}")]
    Protocol(String),
    #[error("cannot start the client's runtime: {0}")]
    Runtime(#[source] std::io::Error),
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    pub fn status(&self) -> Status {
        match self {
            Error::NullPointer(_) => Status::NullPointer,
            Error::InvalidArgument(_) => Status::InvalidArgument,
            Error::UnknownFilter(_) => Status::UnknownFilter,
            Error::Connect { .. } => Status::Connect,
            Error::Deadline { .. } => Status::Deadline,
            Error::Server { code, .. } if is_unreachable(*code) => Status::Connect,
            Error::Server { .. } => Status::Server,
            Error::Forked { .. } => Status::Forked,
            Error::Protocol(_) => Status::Protocol,
            Error::Runtime(_) | Error::Internal(_) => Status::Internal,
        }
    }
}

/// tonic reports a refused or dropped connection as `Unavailable`.
fn is_unreachable(code: tonic::Code) -> bool {
    code == tonic::Code::Unavailable
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_codes_round_trip_and_have_distinct_names() {
        let mut names = std::collections::HashSet::new();
        for code in 0..10 {
            let status = Status::from_code(code).expect("codes 0..10 are all defined");
            assert_eq!(status as i32, code);
            assert!(names.insert(status.name()));
        }
        assert_eq!(Status::from_code(10), None);
    }

    #[test]
    fn unavailable_is_a_connection_failure() {
        let e = Error::Server {
            what: "Open",
            endpoint: "x".into(),
            code: tonic::Code::Unavailable,
            message: String::new(),
        };
        assert_eq!(e.status(), Status::Connect);
        let e = Error::Server {
            what: "Open",
            endpoint: "x".into(),
            code: tonic::Code::NotFound,
            message: String::new(),
        };
        assert_eq!(e.status(), Status::Server);
    }
}
