# SPDX-License-Identifier: Apache-2.0
"""Input and the package's own files: the bounded reader, limits, shipped paths, distro."""
