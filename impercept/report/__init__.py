"""Report: results written as files (CSV, JSON), whole or not at all."""
