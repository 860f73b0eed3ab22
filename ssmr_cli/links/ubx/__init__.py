"""u-blox UBX link: framing and byte-exact encoders, pyubx2 parsing, local ENU, client."""
