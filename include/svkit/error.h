#pragma once
/// \file error.h
/// Exceptions thrown by svkit. Every message names what is wrong (file, byte
/// offset or line, offending value) so a user can act on it. The CLI maps the
/// kinds to exit codes: InvalidArgument -> 1, IoError/FormatError -> 2,
/// AlgorithmError -> 3.
#include <stdexcept>
#include <string>

namespace svkit {

/// Base of all svkit errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A parameter is out of its documented range, or arguments do not fit.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

/// A file cannot be opened, read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A file was read but its content is malformed (bad header, truncated data,
/// index out of range, ...).
class FormatError : public IoError {
 public:
  using IoError::IoError;
};

/// An algorithm could not produce a result it must produce (not for "found
/// nothing": that is returned as data with success = false).
class AlgorithmError : public Error {
 public:
  using Error::Error;
};

/// The user's progress callback returned false.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled by the progress callback") {}
};

}  // namespace svkit
