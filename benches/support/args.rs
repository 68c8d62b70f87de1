//! Command-line values of the bench binaries: `--name VALUE`, or the default.

/// The value after `name`, parsed, or `default` when it is absent or does not parse.
pub(crate) fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
