//! The error type of the AEDAT 4.0 reader and writer.

/// Everything that can go wrong reading or writing an AEDAT 4.0 file. Every variant names the
/// file (or the name given to [`super::AedatReader::from_reader`]) and the byte offset.
#[derive(Debug, thiserror::Error)]
pub enum AedatError {
    /// The underlying reader or writer failed.
    #[error("{file}: I/O error at byte {offset}")]
    Io {
        /// File name.
        file: String,
        /// Byte offset where the operation started.
        offset: u64,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The bytes at `offset` are not what the format requires.
    #[error("{file}: at byte {offset}: expected {expected}")]
    Format {
        /// File name.
        file: String,
        /// Byte offset of the offending structure.
        offset: u64,
        /// What the format requires there (and, where useful, what was found).
        expected: String,
    },
    /// A flatbuffer (header, packet or file data table) does not pass the flatbuffers verifier.
    #[error("{file}: the {what} flatbuffer at byte {offset} does not verify")]
    Flatbuffer {
        /// File name.
        file: String,
        /// Byte offset of the (compressed) flatbuffer in the file.
        offset: u64,
        /// Which flatbuffer (e.g. "EVTS packet").
        what: String,
        /// The verifier's finding.
        source: Box<flatbuffers::InvalidFlatbuffer>,
    },
    /// A compressed packet does not decompress.
    #[error("{file}: the packet at byte {offset} does not decompress as {compression}")]
    Decompress {
        /// File name.
        file: String,
        /// Byte offset of the packet payload.
        offset: u64,
        /// The compression named in the header.
        compression: &'static str,
        /// The decoder's error.
        source: std::io::Error,
    },
    /// The writer was called with arguments that do not match its stream list.
    #[error("{file}: {message}")]
    Usage {
        /// File name.
        file: String,
        /// What was wrong.
        message: String,
    },
}

impl AedatError {
    pub(crate) fn format(file: &str, offset: u64, expected: impl Into<String>) -> Self {
        AedatError::Format {
            file: file.to_string(),
            offset,
            expected: expected.into(),
        }
    }

    pub(crate) fn io(file: &str, offset: u64, source: std::io::Error) -> Self {
        AedatError::Io {
            file: file.to_string(),
            offset,
            source,
        }
    }
}
