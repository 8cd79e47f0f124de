"""What every layer uses: errors, validators, interval arithmetic, small linear algebra."""
