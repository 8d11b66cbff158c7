<?xml version="1.0" encoding="UTF-8"?>
<MTConnectError xmlns:m="urn:mtconnect.org:MTConnectError:2.6" xmlns="urn:mtconnect.org:MTConnectError:2.6" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:schemaLocation="urn:mtconnect.org:MTConnectError:2.6 /schemas/MTConnectError_2.6.xsd">
  <Header creationTime="2025-05-06T10:21:30Z" sender="agent" instanceId="1746526800" version="2.6.0.0" bufferSize="131072"/>
  <Errors>
    <OutOfRange errorCode="OUT_OF_RANGE">
      <ErrorMessage>'from' must be greater than 10904771</ErrorMessage>
      <Request>MTConnectStreams</Request>
      <URI>/sample?from=9999999&amp;count=1000</URI>
      <QueryParameter name="from">
        <Value>9999999</Value>
        <Minimum>10904772</Minimum>
        <Maximum>12907777</Maximum>
      </QueryParameter>
    </OutOfRange>
  </Errors>
</MTConnectError>
